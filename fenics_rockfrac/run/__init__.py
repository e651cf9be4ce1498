"""Running a scene: the pipeline, the recorder of its outputs, checkpoints and health checks."""

from fenics_rockfrac.run.pipeline import RunResult, StepPlan, run_scene

__all__ = ["RunResult", "StepPlan", "run_scene"]
