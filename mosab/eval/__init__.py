"""Evaluation on fixed episode sets (:mod:`~mosab.eval.evaluate`, `mosab eval`),
the metrics (:mod:`~mosab.eval.metrics`) and trajectory figures
(:mod:`~mosab.eval.figures`)."""
