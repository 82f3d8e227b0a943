"""Model-gap workflow (rclpy-free): which physical effect the gear model lacks.

:func:`~.rig.rig_model` configures the model to a record, :func:`~.features.compute_features`
reduces a record to scale-free features with their noise, :mod:`.effects` is the effect
library, :func:`~.workflow.run_model_gap` fits and scores it, :mod:`.report` writes the
report (Markdown, PNG, JSON).
"""

from gear_model_gap.effects import EFFECT_IDS, EFFECTS, Effect
from gear_model_gap.errors import ModelGapError
from gear_model_gap.features import FeatureSet, compute_features, feature_spec
from gear_model_gap.rig import RigModel, rig_model
from gear_model_gap.workflow import GapResult, Step, run_model_gap

__all__ = ['EFFECTS', 'EFFECT_IDS', 'Effect', 'FeatureSet', 'GapResult', 'ModelGapError',
           'RigModel', 'Step', 'compute_features', 'feature_spec', 'rig_model',
           'run_model_gap']
