"""A study: what to run (a TOML file or the paper's, :mod:`motorcap.study.spec`), what it runs on
(:mod:`motorcap.study.setup`) and the pipeline that runs it (:mod:`motorcap.study.pipeline`).

The package imports none of them: the set-up is imported before pandas is, so that the model
budget starts computing in a forked worker while a command's own code loads.
"""
