"""Cross-validation of zrp against Pinocchio, MuJoCo, Drake, iDynTree and PyBullet.

>>> from zrp.validation import validate
>>> run = validate([], states=20, progress=False, worked=False)   # the paper's arm
>>> run.passed
True

The pieces, for your own tests: :mod:`zrp.validation.strategies` (hypothesis arms),
:mod:`zrp.validation.states` (seeded states), :mod:`zrp.validation.engine` (the engine
interface and its adapters; :mod:`zrp.validation.registry` lists them),
:mod:`zrp.validation.compare` (the records),
:mod:`zrp.validation.checks` (model plausibility), :mod:`zrp.validation.report` (the HTML report).
"""

from __future__ import annotations

from .checks import ModelWarning, check_arm
from .compare import QuantityComparison, ValidationRun
from .engine import Engine
from .run import ModelFile, validate
from .states import StateSet, random_states, state_at, state_set

__all__ = [
    "Engine", "ModelFile", "ModelWarning", "QuantityComparison", "StateSet", "ValidationRun",
    "check_arm", "random_states", "state_at", "state_set", "validate",
]
