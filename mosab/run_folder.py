"""Names inside a run folder that the jobs write and :mod:`mosab.report` reads,
kept in a module of their own so that reading run folders never imports the
study or the trainer."""

#: ``<run>/eval/<block>/``: each evaluation block's episodes.csv, summary.json, figures/
EVAL_DIR = "eval"
#: ``<run>/failed.json``: a sweep job that failed (its one-line error and exit code)
FAILED_FILE = "failed.json"
