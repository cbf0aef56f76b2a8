"""Estimators: ICA and blind source separation, road identification, scoring metrics.

* Generic algorithms, independent of the vehicle: :mod:`~estimators.robustica`
  (RobustICA), :mod:`~estimators.fastica` (a FastICA adapter and :func:`make_ica`),
  :mod:`~estimators.bss` (SOBI, AMUSE, joint diagonalisation) and
  :mod:`~estimators.metrics` (MAC, relative error, alignment, band-limited scores).
* Road identification from a car's sensors: :mod:`~estimators.identification` (offline
  methods, :func:`identify_road`) works on the sensor dict of
  :meth:`road_env.SimulationResult.sensors`; its case helpers (``simulate_case``,
  ``perturbed_params``) import :mod:`road_env` to simulate the car.
  :mod:`~estimators.online` (:class:`OnlineRoadEstimator`, registered as
  ``"wheel_eom_delay"``) is the causal estimator of the environment's
  ``"estimated"`` observation by default: the wheel's equation of motion inverted, with the
  wheelbase delay estimated online (``"wheel_eom_delay_hp"``: the same with its preview
  entries high-passed, :func:`~estimators.online.high_passed_preview`); :mod:`~estimators.paper_ica`
  (:class:`PaperICAEstimator`, ``"paper_ica"``) is the paper's RobustICA as a streaming
  estimator, the one of ``observation="ica"``. Both follow the sensor layout of
  :mod:`road_env.simulation`. The names are the ``road_env.estimators`` entry points of
  ``pyproject.toml``.

Nothing here imports :mod:`agents` or the experiment commands (``experiments/``).
"""

from .bss import amuse, joint_diagonalize, sobi
from .fastica import ICA_ALGORITHMS, ICAEstimator, SklearnFastICA, make_ica
from .identification import METHODS, identify_road
from .metrics import (
    Alignment,
    align,
    amari_index,
    band_mac,
    band_relative_error,
    bandpass,
    mac,
    relative_error,
)
from .online import OnlineRoadEstimator
from .paper_ica import PaperICAEstimator
from .robustica import (
    DEFLATIONS,
    ConvergenceWarning,
    RobustICA,
    kurtosis_contrast,
    kurtosis_gradient,
    optimal_step_size,
)

__all__ = [
    "DEFLATIONS",
    "ICA_ALGORITHMS",
    "Alignment",
    "ConvergenceWarning",
    "ICAEstimator",
    "METHODS",
    "OnlineRoadEstimator",
    "PaperICAEstimator",
    "RobustICA",
    "SklearnFastICA",
    "align",
    "amari_index",
    "amuse",
    "band_mac",
    "band_relative_error",
    "bandpass",
    "identify_road",
    "joint_diagonalize",
    "kurtosis_contrast",
    "kurtosis_gradient",
    "make_ica",
    "mac",
    "optimal_step_size",
    "relative_error",
    "sobi",
]
