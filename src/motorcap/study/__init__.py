"""A study: what to run (a TOML file or the paper's) and the pipeline that runs it."""

from motorcap.study.pipeline import StudyResult, run_study
from motorcap.study.spec import Study, load_study, paper_study

__all__ = ["Study", "StudyResult", "load_study", "paper_study", "run_study"]
