"""pcaif_apps: the applications over :mod:`pcaif_model`: the ``pcaif`` command, offline training
loops, data fetching, plots, the paper's experiments and the baselines."""
