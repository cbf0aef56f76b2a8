r"""Online, batched, blind road estimator, the default of the environment's ``"estimated"``
observation.

:class:`OnlineRoadEstimator` is the causal, streaming form of the blind ``"delay"`` method of
:mod:`estimators.identification`, extended for 100 Hz samples and active control. It
implements :class:`road_env.estimator.RoadEstimator`; the class itself is the factory
(``HalfCarEnv(observation="estimated", estimator=OnlineRoadEstimator)``; use
``functools.partial`` to change its options). Everything per sample runs in one compiled
kernel over the batch (:mod:`estimators.online_kernel`).

Physics used (no vehicle parameter is read except the wheelbase)
----------------------------------------------------------------
* **Corner relation** (the wheel's equation of motion, tyre linearised; ``u`` the actuator
  force, positive pushes the body up and the wheel down)::

      h = z_w + a_1 z_w'' + a_2 dl + a_3 dl' + a_4 u      (a_1 = m_w/k_w, a_2 = -k_b/k_w,
                                                            a_3 = -b_b/k_w, a_4 = 1/k_w)

  holds at every sample instant, aliasing included, so it is applied sample-wise with the
  *measured* wheel acceleration: the estimate's samples carry the same aliased content as
  the true road's samples.
* **Body relation** (rigid body): the acceleration at each mount is an instantaneous linear
  combination of the two suspension forces, the actuator forces and the seat force,
  ``z_bc'' = sum_j (alpha_cj dl_j + beta_cj dl_j' + gamma_cj u_j + nonlinear spring terms
  dl_j^2, dl_j^3) + delta_c z_d''``. Its 11 coefficients per mount are fitted by least
  squares on the high-passed signals (no delay, so no aliasing problem). The fitted model
  is used twice:

  1. *denoising*: the body displacement ``Z_b`` is the double integral of the model
     acceleration (built from the deflections, rates, forces and seat acceleration), whose
     noise is several times below that of the 0.05 m/s^2 accelerometer: the double
     integration's low-frequency noise, the limit on smooth roads (class A), drops
     accordingly;
  2. *force timing*: the env holds the force constant over each control interval and
     reports the value at its end (zero-order hold). The trapezoidal integral of the samples
     misplaces that staircase: in z-transforms the exact double integral of the staircase is
     ``dt^2/2 (1 + z^-1)/(1 - z^-1)^2`` against the bilinear ``dt^2/4 (1 + z^-1)^2/(1 - z^-1)^2``,
     a difference of exactly ``(dt/2)`` times the bilinear single integral, which is added
     with the fitted ``gamma``. (With ``actuator_tau > 0`` the force is no longer a
     staircase and this correction is approximate.)

  ``Z_b`` is the double integral of the measured mount acceleration before the first body
  fit, and while an actuator force acts but the body fit has been solved on less than
  ``force_data`` (0.5 s) of rows with a non-zero force (counted with the fit's forgetting). A
  passive drive leaves the force gains ``gamma`` unidentified (0); once a controller acts,
  a model without them would omit the force's acceleration, and the double integration
  (corner ``f_hp``) would carry that error for tens of seconds, in the preview and in the
  delay fit's rows. The choice changes only the integrator's input, so it causes no step.
* **Delay relation** (blind identification of ``a_1..a_4``, as the offline method): the
  rear wheel reads the front road ``tau = wheelbase / speed`` later,
  ``c_r^T x_r(t) = c_f^T x_f(t - tau)``, coefficient 1 on ``z_w`` (the scale rule).
  Fit on signals band-passed to ``band`` (default 0.5-20 Hz, causal Butterworth: the same
  filter on every channel, so the relation still holds), optionally followed by a low shelf
  (``fit_shelf``) that weighs the rows' low band less: there the rows carry
  most of their power and the double integrations' slow error, while the wheel-hop
  coefficients are set above it (docs/estimation-tuning.md). Evaluated ``lead`` samples in the
  past so that the fractional delay ``tau / control_dt`` is applied by a symmetric
  Kaiser-windowed sinc FIR of ``2 lead`` taps using past samples only.
* **Delay estimate** (blind, online): the measured speed carries an odometry bias, so
  ``wheelbase / measured speed`` is only the prior of ``tau``. Three *candidate fits* solve
  the delay relation by least squares at the lags ``c - s, c, c + s`` samples (4-point
  Lagrange reads of the ring, each with its own coefficients, so a lag error is not
  absorbed by coefficients fitted at that lag; forgetting time ``delay_memory``).
  ``delay_track`` seconds after the delay rows start, and at every solve after that,
  ``tau`` moves to the vertex of the parabola through the three residuals. The candidates
  start coarse (``s`` = 1, ``c`` the integer lag nearest the prior), re-centre on the
  nearest integer while the vertex is more than 0.75 ``s`` from ``c``, then turn fine
  (``s = delay_spacing``, 0.25) around the vertex and follow it: under a feedback force the
  residual has a sharp minimum and flat sides beyond half a sample, so that a parabola
  through lags a sample apart puts the vertex towards ``c`` (by 0.37 samples, 3.6 %, under
  a skyhook at 25 m/s). When ``tau`` has moved by more than
  ``delay_reset`` (10 %) since the delay fit's rows began, its normal equations restart;
  smaller moves keep the rows, which the forgetting replaces. The true speed or delay is
  never read.

Aliasing and the instrument
---------------------------
The sensors come at ``control_dt`` without an anti-alias filter. At 25-30 m/s the road has
content above the 50 Hz Nyquist frequency, which the wheel acceleration carries
(``z_w'' ~ (k_w/m_w) h`` above wheel hop) and which a fractional delay cannot move
correctly. Ordinary least squares then shrinks ``a_1``. The fit is therefore an
**instrumental-variable** solve: the instrument for the wheel-acceleration column is the
second difference (5-point stencil) of the wheel displacement band-passed to
``instrument_band`` (6-12 Hz), a signal that is correlated with the true wheel acceleration
around wheel hop but carries almost no aliased content (the wheel displacement falls off as
``1/f^2`` above hop) nor the accelerometer's noise. The band starts at 6 Hz because the
wheel displacement is the body displacement (double-integrated body accelerations, whose
noise grows as ``1/f^2`` downwards) minus the deflection, and that noise is also in the
fit's left-hand side, so instrument content below wheel hop correlates with the equation
error. How the band was chosen: ``docs/estimation-tuning.md``.

If the IV solution's residual exceeds ``iv_guard`` times the least-squares residual,
or if it breaks the sign structure of the wheel's equation of motion (``a_1 > 0``,
``a_2 < 0``, ``a_4 >= 0``) or puts ``a_1`` below the least-squares value (which errors in
the wheel-acceleration regressor shrink: attenuation bias), the instrument is taken as weak
and the least-squares solution is used.

Streaming and cadence
---------------------
Each step adds one row to running normal equations with exponential forgetting (time
constant ``memory``: a sliding window of that length); every ``refit_every`` seconds the
small systems (11 x 11 body, 8 x 8 delay) are solved in the kernel. The rows are added in
batches, before each solve and whenever :data:`estimators.online_kernel.ROW_BUFFER` (64)
steps are pending: the same sums in the same order as a row at every step, with far less
of the state touched per step. The body fit starts at
once and is first solved at ``body_start``; delay rows are accumulated from
``body_start + settle`` (after the fit band's filters settle on the denoised signals); the
delay fit is first solved, and ``ready`` set, at ``warmup`` seconds. Before that the
coefficients are ``[1, 0, 0, 0, 0]`` (the wheel displacement alone).

Outputs: columns 0-1 the current front and rear road estimates; columns ``2 + i``
(i = 0..P) the rear road at ``t + i control_dt``, i.e. the front estimate
``tau - i control_dt`` ago, read from its history by 4-point Lagrange interpolation
(linear within the newest sample; entries beyond ``tau`` repeat the newest estimate, which
the env masks). Column 2, the reference the env subtracts from every entry, takes the rear
estimate's content above ``rear_hp`` (2 Hz) instead, in the proportion
``min(1, 4 sin^2(pi mu))`` of the read's fraction ``mu`` of a sample
(:func:`estimators.history.blend_reference`).

The preview and aliasing
------------------------
The road has content above the 50 Hz Nyquist frequency (the contact-patch low-pass at
4 cycles/m is at 60 Hz at 15 m/s, 120 Hz at 30 m/s), and the estimate's samples carry it,
aliased, as the true road's samples do. At an integer ``tau`` the rear wheel's samples are
the front wheel's, aliasing included. At a fractional ``tau`` a read between front samples
puts an aliased component at the phase of its alias, off by ``2 pi mu``: no interpolator
moves it, and the shortest preview differences are dominated by that content (the
measurements with interpolators read from the true samples: ``docs/estimation.md``). The
rear corner's own samples are taken where the rear wheel is, so they carry it at the right
phase. The two corners' estimates differ at low frequency (each is double
integrated on its own), so only the rear estimate's high band is used; at an integer
``tau`` the front read is exact and the weight is 0.

All estimates are high-passed twice (``L^2``, ``L`` the causal second-order Butterworth
high-pass at ``f_hp``, default 0.02 Hz; the body relation is fitted on ``L``-filtered
signals, and the double integral takes its input after that, hence ``L^2`` on every corner
channel): no inertial sensor observes road elevation at very low frequency.
"""

from __future__ import annotations

import functools
import math
import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import bilinear, butter

from road_env.layout import record
from road_env.validation import check_nonnegative, check_positive

from ._checks import batch_error, check_batch, check_count, check_indices
from .online_kernel import (
    _D_CENTRE,
    _D_LAG,
    _D_LAG_ROWS,
    _D_SPACING,
    _N_BODY_ROW,
    _N_DSTATE,
    _N_PACK,
    _STATE_FIELDS,
    N_BODY,
    N_CAND,
    N_CORNER,
    N_FREE,
    N_SENSORS,
    ROW_BUFFER,
    Settings,
    _kernel_state,
    _KernelState,
    _sections,
    _set_lag,
    _update_kernel,
)

__all__ = ["HIGH_PASSED_PREVIEW_HZ", "OnlineRoadEstimator", "high_passed_preview"]


# Batches of at least this many members are updated in parts on threads (the kernel
# releases the GIL and members share nothing, so the result is the serial one).
_THREADED_BATCH = 256
_THREADS = max(1, min(8, os.cpu_count() or 1))
_POOL: list[ThreadPoolExecutor] = []  # one pool per process, made on first use


@functools.lru_cache(maxsize=8)
def _thread_parts(n: int) -> tuple[slice, ...]:
    """Contiguous parts of n members, one per thread (kept: a batch's size rarely changes)."""
    bounds = np.linspace(0, n, _THREADS + 1).round().astype(int)
    return tuple(slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:], strict=True))


def _shown(speed: np.ndarray) -> np.ndarray:
    """The speeds an error message shows: all of one update's (k, 1); of a sequence (k, T),
    which a warm-up makes k x 128 long, the non-finite and non-positive ones, else the
    smallest."""
    if speed.shape[1] == 1:
        return speed[:, 0]
    bad = speed[~(np.isfinite(speed) & (speed > 0.0))]
    return bad if bad.size else speed.min(keepdims=True).ravel()


def _band_sections(band: tuple[float, float], dt: float) -> NDArray[np.float64]:
    """Second-order sections of a causal Butterworth band pass (order 4 prototype)."""
    return np.ascontiguousarray(butter(4, band, btype="band", fs=1 / dt, output="sos"))


def _fit_sections(band: tuple[float, float], shelf: tuple[float, float] | None,
                  dt: float) -> NDArray[np.float64]:
    """Second-order sections of the fit's filter: the band pass (:func:`_band_sections`)
    and, if ``shelf`` is ``(corner, gain)``, the low shelf ``(s + gain w_c) / (s + w_c)``
    (bilinear, ``w_c = 2 pi corner``)."""
    sos = _band_sections(band, dt)
    if shelf is not None:
        wc = 2.0 * math.pi * shelf[0]
        b, a = bilinear([1.0, shelf[1] * wc], [1.0, wc], fs=1 / dt)
        sos = np.vstack([sos, [b[0] / a[0], b[1] / a[0], 0.0, 1.0, a[1] / a[0], 0.0]])
    return np.ascontiguousarray(sos)


class OnlineRoadEstimator:
    """Causal blind road estimator, batched over ``n_envs`` (a ``RoadEstimator``).

    Parameters
    ----------
    n_envs : int
        Batch size.
    sim_dt : float
        Simulation step [s] (validated, otherwise unused: the samples come at ``control_dt``).
    control_dt : float
        Step of the sensor samples [s].
    params : VehicleParams
        Only the geometry ``params.wheelbase`` [m] is used.
    preview_steps : int
        P, the number of rear-preview columns returned by :meth:`update`.
    band : (float, float), default (0.5, 20.0)
        Pass band of the delay fit [Hz] (causal Butterworth, order 4 prototype).
    fit_shelf : (float, float) or None, default None
        ``(corner [Hz], gain)`` of a first-order low shelf after the fit band, the same on
        every channel: ``(s + gain w_c) / (s + w_c)``, ``w_c = 2 pi corner`` (bilinear,
        not prewarped), whose gain is ``gain`` (0 < gain < 1) well below
        ``gain * corner``, ``sqrt((1 + gain^2) / 2)`` at the corner and 1 well above it,
        so that the low band, where the double integrations' error is largest, weighs less
        in the fit without being removed from it. None: no shelf.
    instrument_band : (float, float), default (6.0, 12.0)
        Band of the wheel displacement whose second difference instruments the wheel
        acceleration [Hz].
    refit_every : float, default 0.5
        Cadence of the solves [s].
    body_start : float, default 2.0
        First solve of the body relation [s after reset].
    settle : float, default 2.0
        Delay rows are accumulated from ``body_start + settle`` [s].
    warmup : float, default 10.0
        First solve of the delay relation, when ``ready`` turns True [s].
    memory : float, default 60.0
        Time constant of the exponential forgetting of both fits [s].
    f_hp : float, default 0.02
        Corner of the causal high-pass and double integration [Hz].
    lead : int, default 8
        Half-length of the fractional-delay FIR and the lag of the fit rows [samples].
    iv_guard : float, default 10.0
        The IV solution is used unless its residual exceeds this many times the
        least-squares residual.
    min_speed : float, default 2.0
        Lowest measured speed :meth:`update` accepts [m/s] (sets the history length).
    delay_memory : float, default 20.0
        Time constant of the exponential forgetting of the candidate-lag fits [s].
    delay_track : float, default 2.0
        The candidate-lag fits start with the delay rows (``body_start + settle``); the
        delay is first moved to their best lag this long after [s], then at every solve
        (and again this long after the candidates move by a sample).
    delay_reset : float, default 0.1
        When the delay has moved by more than this fraction since the delay-fit rows were
        started, their normal equations are restarted (and solved again once
        ``2 / band[0]`` seconds of rows are in). A restart on a smooth road costs more than
        rows a few per cent off the delay do (docs/estimation.md).
    delay_spacing : float, default 0.25
        Spacing of the fine candidate lags [samples], in (0, 1): once the coarse
        candidates (a sample apart) place the delay within 0.75 samples of their centre,
        candidates this far apart take over around it.
    force_data : float, default 0.5
        While an actuator force acts, the body model's acceleration is double-integrated
        only once the body fit has been solved on at least this much driving with a
        non-zero force (seconds of rows, forgotten as the fit's rows); until then the
        measured mount acceleration is (0: the body model whenever it has been solved).
        Below ``memory / 2``.
    rear_hp : float, default 2.0
        Corner [Hz] of the second-order Butterworth high-pass through which the rear
        corner's own estimate corrects the preview's reference, the rear road now
        (:func:`blend_reference`); 0 turns the correction off (the reference is then the
        front history read at the delay).
    preview_hp : float, default 0.0
        Corner [Hz] of a first-order high-pass through which every entry passes, each a
        difference from the reference (the front entry, front road now minus rear road now,
        and each preview entry, rear road ahead minus rear road now); the estimates
        returned are the reference plus the filtered entries, the front road now included
        (so ``road_estimate[:, 0]``, and the env's ``info["road_estimate"]``, is then the
        reference plus the filtered front entry). It attenuates the slow part of the
        entries' error, sensor noise through the double integrations, and their own slow
        content alike (docs/estimation.md). 0 turns it off.

    Attributes
    ----------
    ready : ndarray of bool, shape (n_envs,)
        Whether each member's delay fit has been solved since its reset.
    coefficients : ndarray, shape (n_envs, 2, 5)
        Current corner coefficients on [wheel displacement, wheel acceleration, deflection,
        deflection rate, force] (front, rear); the first is 1.
    body_gain : ndarray, shape (n_envs, 11, 2)
        Current body-relation coefficients (regressors dl1, dl2, rate1, rate2, u1, u2, seat
        acc, dl1^2, dl2^2, dl1^3, dl2^3; targets front and rear mount acceleration).
    road_estimate : ndarray, shape (n_envs, 2)
        Latest front and rear road estimates [m] (the front one through the entries'
        high-pass when ``preview_hp`` > 0).
    """

    def __init__(
        self, n_envs: int, sim_dt: float, control_dt: float, params: Any,
        preview_steps: int, *, band: tuple[float, float] = (0.5, 20.0),
        fit_shelf: tuple[float, float] | None = None,
        instrument_band: tuple[float, float] = (6.0, 12.0), refit_every: float = 0.5,
        body_start: float = 2.0, settle: float = 2.0, warmup: float = 10.0,
        memory: float = 60.0, f_hp: float = 0.02, lead: int = 8, iv_guard: float = 10.0,
        min_speed: float = 2.0, delay_memory: float = 20.0,
        delay_track: float = 2.0, delay_reset: float = 0.1, delay_spacing: float = 0.25,
        force_data: float = 0.5, rear_hp: float = 2.0, preview_hp: float = 0.0,
    ) -> None:
        self.n_envs = check_count("n_envs", n_envs)
        self.preview_steps = check_count("preview_steps", preview_steps)
        check_positive("sim_dt", sim_dt)
        dt = self.control_dt = check_positive("control_dt", control_dt)
        for name, value in (("refit_every", refit_every), ("body_start", body_start),
                            ("settle", settle), ("warmup", warmup), ("memory", memory),
                            ("f_hp", f_hp), ("iv_guard", iv_guard), ("min_speed", min_speed),
                            ("delay_memory", delay_memory),
                            ("delay_track", delay_track), ("delay_reset", delay_reset)):
            check_positive(name, value)
        check_nonnegative("force_data", force_data)
        check_nonnegative("rear_hp", rear_hp)
        check_nonnegative("preview_hp", preview_hp)
        if not 0.0 < delay_spacing < 1.0:
            raise ValueError(f"delay_spacing must be in (0, 1) samples; got {delay_spacing!r}")
        if force_data >= 0.5 * memory:
            raise ValueError(f"force_data ({force_data!r} s) must be below memory / 2 "
                             f"({0.5 * memory:g} s), so that the forgetting fit's count of "
                             "forced rows reaches it within one memory")

        self.lead = check_count("lead", lead)
        if self.lead < 2:
            raise ValueError(f"lead must be >= 2 samples (the stencil's half-width); got {lead}")
        nyq = 0.5 / dt
        for name, b in (("band", band), ("instrument_band", instrument_band)):
            if not (len(b) == 2 and 0 < b[0] < b[1] < nyq):
                raise ValueError(f"{name} must satisfy 0 < low < high < {nyq:g} Hz; got {b!r}")
        if fit_shelf is not None:
            shelf_error = ValueError("fit_shelf must be None or (corner, gain) with 0 < "
                                     f"corner < {nyq:g} Hz and 0 < gain < 1; got {fit_shelf!r}")
            try:
                corner, gain = (float(v) for v in fit_shelf)
            except (TypeError, ValueError):
                raise shelf_error from None
            if not (0.0 < corner < nyq and 0.0 < gain < 1.0):
                raise shelf_error
            fit_shelf = (corner, gain)
        if f_hp >= band[0]:
            raise ValueError(f"f_hp ({f_hp!r} Hz) must be below the fit band ({band[0]!r} Hz)")
        if rear_hp >= nyq:
            raise ValueError(f"rear_hp must be below {nyq:g} Hz (0: off); got {rear_hp!r}")
        if preview_hp >= band[0]:
            raise ValueError(f"preview_hp must be below the fit band's low edge {band[0]:g} Hz "
                             f"(0: off); got {preview_hp!r}")
        steps = {name: int(round(value / dt)) for name, value in (
            ("refit_every", refit_every), ("body_start", body_start),
            ("delay_start", body_start + settle), ("warmup", warmup),
            ("track", body_start + settle + delay_track))}
        if steps["warmup"] - steps["delay_start"] < 2.0 / (band[0] * dt):
            raise ValueError(
                f"warmup={warmup!r} s leaves less than {2.0 / band[0]:g} s of delay-fit data "
                f"after body_start + settle = {body_start + settle:g} s for the band's low "
                f"edge {band[0]:g} Hz")
        self.wheelbase = check_positive("params.wheelbase", float(params.wheelbase))
        self.min_speed = float(min_speed)
        self.options = {"band": tuple(map(float, band)),
                        "fit_shelf": fit_shelf,
                        "instrument_band": tuple(map(float, instrument_band)),
                        "refit_every": float(refit_every), "body_start": float(body_start),
                        "settle": float(settle), "warmup": float(warmup),
                        "memory": float(memory), "f_hp": float(f_hp), "lead": self.lead,
                        "iv_guard": float(iv_guard), "min_speed": self.min_speed,
                        "delay_memory": float(delay_memory),
                        "delay_track": float(delay_track), "delay_reset": float(delay_reset),
                        "delay_spacing": float(delay_spacing),
                        "force_data": float(force_data), "rear_hp": float(rear_hp),
                        "preview_hp": float(preview_hp)}
        # The delay fit is solved on at least min_rows rows since its last restart (a
        # quarter of them for the first solve, at warmup): all rows after the first delay
        # move, at most 2 / band[0] seconds.
        self._cfg = record(Settings(
            lam_body=math.exp(-dt / memory), lam_delay=math.exp(-dt / memory),
            refit_every=float(max(1, steps["refit_every"])),
            body_start=float(max(1, steps["body_start"])),
            delay_start=float(steps["delay_start"]), warmup=float(steps["warmup"]),
            ridge=1e-9, dt=float(dt), lead=float(self.lead), iv_guard=float(iv_guard),
            lam_candidates=math.exp(-dt / delay_memory), track_start=float(steps["track"]),
            delay_reset=float(delay_reset), fine_spacing=float(delay_spacing),
            min_rows=float(max(1, min(steps["warmup"] - steps["track"],
                                      round(2.0 / (band[0] * dt))))),
            force_rows=float(force_data / dt), rear_blend=1.0 if rear_hp > 0.0 else 0.0,
            entry_pole=math.exp(-2.0 * math.pi * preview_hp * dt)))
        self._bq = _sections(f_hp, dt)
        self._fit_sos = _fit_sections(band, fit_shelf, dt)
        self._ins_sos = _band_sections(instrument_band, dt)
        # The reference's high-pass (a pass-through placeholder when rear_hp is 0: unused).
        self._ref_sos = (np.ascontiguousarray(butter(2, rear_hp, btype="highpass", fs=1 / dt,
                                                     output="sos"))
                         if rear_hp > 0.0 else np.array([[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]]))
        n = self.n_envs
        n_sec = self._fit_sos.shape[0]
        # Room for the estimated delay up to 1.5 times the prior at min_speed, and for the
        # rows of the steps whose fit rows are pending (ROW_BUFFER).
        max_lag = 1.5 * self.wheelbase / (self.min_speed * dt)
        self._len = int(math.ceil(max_lag)) + 2 * self.lead + 8 + ROW_BUFFER
        self._taps = np.zeros((n, 2 * self.lead))
        self._k0 = np.zeros(n, dtype=np.int64)
        self._dstate = np.zeros((n, _N_DSTATE))
        self._cand = np.zeros((n, N_CAND, _N_PACK))
        self._steps = np.zeros(n, dtype=np.int64)
        self._zf = np.zeros((n, 27, 2))
        self._zb = np.zeros((n, 2, N_CORNER, n_sec, 2))
        self._zi = np.zeros((n, 2, self._ins_sos.shape[0], 2))
        self._zr = np.zeros((n, 1, 2))
        self._ring = np.zeros((n, self._len, 2, N_CORNER))
        self._iring = np.zeros((n, self._len, 2))
        self._ering = np.zeros((n, self._len))
        self._eh = np.zeros((n, self.preview_steps + 1, 2))
        self._hbuf = np.zeros((n, ROW_BUFFER, _N_BODY_ROW))
        self._pend = np.zeros(n, dtype=np.int64)
        self._pos = np.zeros(n, dtype=np.int64)
        self._count = np.zeros(n, dtype=np.int64)
        self._b_aa = np.zeros((n, N_BODY, N_BODY))
        self._b_ay = np.zeros((n, N_BODY, 2))
        self.body_gain = np.zeros((n, N_BODY, 2))
        self._body_ok = np.zeros(n, dtype=bool)
        self._frows = np.zeros((n, 2))
        self._d_za = np.zeros((n, N_FREE, N_FREE))
        self._d_zy = np.zeros((n, N_FREE))
        self._d_aa = np.zeros((n, N_FREE, N_FREE))
        self._d_ay = np.zeros((n, N_FREE))
        self._d_yy = np.zeros(n)
        self.coefficients = np.zeros((n, 2, N_CORNER))
        self.coefficients[:, :, 0] = 1.0
        self.ready = np.zeros(n, dtype=bool)
        self.road_estimate = np.zeros((n, 2))
        self._started = np.zeros(n, dtype=bool)
        self._delay_set = np.zeros(n, dtype=bool)
        self._n_unset = n
        self._state = self._make_state()

    def _make_state(self) -> _KernelState:
        """The kernel's :class:`_KernelState` of this estimator's arrays (updated in place,
        never replaced, so the structure stays theirs)."""
        fields = {
            "started": self._started, "settings": self._cfg, "bq": self._bq,
            "fit_sos": self._fit_sos, "ins_sos": self._ins_sos, "ref_sos": self._ref_sos,
            "taps": self._taps, "k0": self._k0, "dstate": self._dstate, "cand": self._cand,
            "steps": self._steps, "zf": self._zf, "zb": self._zb, "zi": self._zi,
            "zr": self._zr, "ring": self._ring, "iring": self._iring, "ering": self._ering,
            "pos": self._pos, "count": self._count, "b_aa": self._b_aa, "b_ay": self._b_ay,
            "gain": self.body_gain, "body_ok": self._body_ok, "frows": self._frows,
            "d_za": self._d_za, "d_zy": self._d_zy, "d_aa": self._d_aa, "d_ay": self._d_ay,
            "d_yy": self._d_yy, "coef": self.coefficients, "ready": self.ready,
            "road_est": self.road_estimate, "eh": self._eh, "hbuf": self._hbuf,
            "pend": self._pend}
        return _kernel_state(tuple(fields[name] for name in _STATE_FIELDS))

    def __getstate__(self) -> dict:
        # The kernel's structure refers to these arrays; a copy gets one of its own.
        state = self.__dict__.copy()
        del state["_state"]
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._state = self._make_state()

    def _check_indices(self, indices: ArrayLike) -> NDArray[np.int64]:
        return check_indices(indices, self.n_envs)

    def reset(self, indices: ArrayLike) -> None:
        """Start new drives for members ``indices`` (int array_like, shape (k,)).

        The prior of the wheelbase delay is set at the member's first :meth:`update` from the
        speed measured then."""
        idx = self._check_indices(indices)
        for name in ("_zf", "_zb", "_zi", "_zr", "_ring", "_iring", "_ering", "_b_aa", "_b_ay",
                     "body_gain", "_d_za", "_d_zy", "_d_aa", "_d_ay", "_d_yy", "road_estimate",
                     "_dstate", "_cand", "_frows", "_eh"):
            getattr(self, name)[idx] = 0.0
        self._pos[idx] = 0
        self._pend[idx] = 0
        self._count[idx] = 0
        self._steps[idx] = 0
        self._body_ok[idx] = False
        self.ready[idx] = False
        self.coefficients[idx] = 0.0
        self.coefficients[idx, :, 0] = 1.0
        self._delay_set[idx] = False
        self._n_unset = int((~self._delay_set).sum())
        self._started[idx] = True

    def _set_delay(self, idx: np.ndarray, speed: np.ndarray) -> None:
        """The prior wheelbase delay of members idx from their measured speed, and the
        candidate lags around it."""
        for i, v in zip(idx.tolist(), speed.tolist(), strict=True):
            lag = self.wheelbase / (v * self.control_dt)
            _set_lag(i, lag, self.lead, self._taps, self._k0, self._dstate)
            self._dstate[i, _D_LAG_ROWS] = lag
            self._dstate[i, _D_CENTRE] = max(1, round(lag))
            self._dstate[i, _D_SPACING] = 1.0
        self._delay_set[idx] = True
        self._n_unset = int((~self._delay_set).sum())

    @property
    def delay(self) -> NDArray[np.float64]:
        """(n_envs,) the wheelbase delay each member uses now [s] (its own estimate)."""
        return self._dstate[:, _D_LAG] * self.control_dt

    def _kernel_args(self, idx: np.ndarray, s: np.ndarray, f: np.ndarray, v: np.ndarray,
                     out: np.ndarray) -> tuple:
        """The arguments of :func:`_update_kernel` for the members idx (rows of s, f, v,
        out)."""
        return (idx, s, f, v, self.min_speed, self._state, out)

    def _update_threaded(self, idx: np.ndarray, s: np.ndarray, f: np.ndarray, v: np.ndarray,
                         out: np.ndarray) -> int:
        """:func:`_update_kernel` on contiguous parts of the batch, one per thread; the
        batch is checked whole first, so that a rejected call changes no member."""
        code = check_batch(idx, s, f, v, self.min_speed, self.n_envs, self._started)
        if code:
            return code
        if not _POOL:
            _POOL.append(ThreadPoolExecutor(max_workers=_THREADS - 1,
                                            thread_name_prefix="road-estimator"))
        parts = _thread_parts(idx.size)
        jobs = [_POOL[0].submit(_update_kernel,
                                *self._kernel_args(idx[p], s[p], f[p], v[p], out[p]))
                for p in parts[1:]]
        p = parts[0]
        codes = [_update_kernel(*self._kernel_args(idx[p], s[p], f[p], v[p], out[p]))]
        return max(codes + [job.result() for job in jobs])

    def update(self, indices: ArrayLike, sensors: ArrayLike, force: ArrayLike,
               speed: ArrayLike) -> NDArray[np.float64]:
        """Feed one sample per member; return the current estimates and the rear preview.

        Parameters
        ----------
        indices : array_like of int, shape (k,)
            Batch members (each reset before).
        sensors : array_like, shape (k, 9)
            Measured values in the order of ``road_env.simulation.SENSOR_CHANNELS``.
        force : array_like, shape (k, 2)
            Actuator forces acting at this instant [N] (the values over the control interval
            that ends now).
        speed : array_like, shape (k,)
            Measured vehicle speed [m/s] (finite, at least ``min_speed``); the first update
            after a reset sets the prior of the wheelbase delay from it, which the
            estimator then estimates itself (:attr:`delay`).

        Returns
        -------
        ndarray, shape (k, preview_steps + 3)
            [0] front and [1] rear road estimate now [m] (each from its own corner); then
            [2 + i] the rear road at ``t + i control_dt``, i = 0..P, read from the
            front-road estimate history (i = 0: the road under the rear wheel now as the
            front wheel saw it, above ``rear_hp`` partly as the rear wheel sees it, see
            :func:`blend_reference`; beyond the wheelbase delay: the newest front
            estimate).
            Always finite.

        Raises
        ------
        ValueError
            Bad indices, wrong shapes, non-finite values, a member never reset.
        """
        idx = self._indices(indices)
        s = np.ascontiguousarray(sensors, dtype=np.float64)
        f = np.ascontiguousarray(force, dtype=np.float64)
        k = idx.shape[0]
        if s.shape != (k, N_SENSORS):
            raise ValueError(f"sensors must have shape ({k}, {N_SENSORS}); got {s.shape}")
        if f.shape != (k, 2):
            raise ValueError(f"force must have shape ({k}, 2); got {f.shape}")
        v = np.ascontiguousarray(speed, dtype=np.float64)
        if v.shape != (k,):
            raise ValueError(f"speed must have shape ({k},); got {v.shape}")
        return self._feed(idx, s.reshape(k, 1, N_SENSORS), f.reshape(k, 1, 2), v.reshape(k, 1))

    def update_sequence(self, indices: ArrayLike, sensors: ArrayLike, force: ArrayLike,
                        speed: ArrayLike) -> None:
        """Feed T samples per member, in time order: what T calls of :meth:`update` do,
        without their estimates (the environment's warm-up drive feeds its samples so).

        ``sensors`` (k, T, 9), ``force`` (k, T, 2) and ``speed`` (k, T) are the arguments
        of T updates, stacked along axis 1. Each member's samples run one after the other
        in the compiled update. A rejected call (the errors of :meth:`update`) changes
        nothing.
        """
        idx = self._indices(indices)
        s = np.ascontiguousarray(sensors, dtype=np.float64)
        f = np.ascontiguousarray(force, dtype=np.float64)
        v = np.ascontiguousarray(speed, dtype=np.float64)
        k = idx.shape[0]
        if s.ndim != 3 or s.shape[0] != k or s.shape[2] != N_SENSORS:
            raise ValueError(f"sensors must have shape ({k}, T, {N_SENSORS}); got {s.shape}")
        n = s.shape[1]
        if f.shape != (k, n, 2):
            raise ValueError(f"force must have shape ({k}, {n}, 2); got {f.shape}")
        if v.shape != (k, n):
            raise ValueError(f"speed must have shape ({k}, {n}); got {v.shape}")
        if n:
            self._feed(idx, s, f, v)
        else:  # no samples: only the members are checked
            code = check_batch(idx, s, f, v, self.min_speed, self.n_envs, self._started)
            if code:
                raise ValueError(batch_error(code, self.min_speed, idx, v))

    def _indices(self, indices: ArrayLike) -> np.ndarray:
        return indices if (isinstance(indices, np.ndarray) and indices.dtype == np.int64
                           and indices.ndim == 1) else self._check_indices(indices)

    def _feed(self, idx: np.ndarray, s: np.ndarray, f: np.ndarray,
              v: np.ndarray) -> NDArray[np.float64]:
        """The compiled update of samples ``s`` (k, T, 9), ``f`` (k, T, 2), ``v`` (k, T);
        returns the estimates after the last one (k, P + 3)."""
        k = idx.shape[0]
        if self._n_unset:
            inside = (idx >= 0) & (idx < self.n_envs)  # the kernel rejects the others
            unset = inside & ~self._delay_set[np.where(inside, idx, 0)]
            if unset.any():
                # The first sample sets the delay prior: check the whole batch first, so
                # that a rejected call changes nothing.
                code = check_batch(idx, s, f, v, self.min_speed, self.n_envs, self._started)
                if code:
                    raise ValueError(batch_error(code, self.min_speed, idx, _shown(v)))
                self._set_delay(idx[unset], v[unset, 0])
        out = np.empty((k, self.preview_steps + 3))
        if k >= _THREADED_BATCH and _THREADS > 1:
            code = self._update_threaded(idx, s, f, v, out)
        else:
            code = _update_kernel(*self._kernel_args(idx, s, f, v, out))
        if code:
            raise ValueError(batch_error(code, self.min_speed, idx, _shown(v)))
        return out


HIGH_PASSED_PREVIEW_HZ = 0.1
"""``preview_hp`` of :func:`high_passed_preview` [Hz]: a round value, not tuned."""


def high_passed_preview(**kwargs: Any) -> OnlineRoadEstimator:
    """:class:`OnlineRoadEstimator` with its entries high-passed at
    :data:`HIGH_PASSED_PREVIEW_HZ` (``preview_hp``), its other options as given; registered
    as ``"wheel_eom_delay_hp"``."""
    return OnlineRoadEstimator(**{"preview_hp": HIGH_PASSED_PREVIEW_HZ, **kwargs})
