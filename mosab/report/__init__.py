"""Reports: study run folders -> markdown with the paper's tables, statistics
over seeds, learning curves and trajectory figures (:mod:`mosab.report.build`)."""
