"""The margin rule: how much of the limits a model-based plan may use, from the evidence.

The look-ahead controller plans its viable set with the limits scaled by a margin μ
(the rest is the feedback's reserve). With an identified model, μ follows the evidence
the identifier has, per joint i, in torque units relative to :math:`\\tau^{max}_i`:

.. math::

    \\epsilon = \\max_i \\frac{k\\,\\sigma_i + \\bar r_i}{\\tau^{max}_i}, \\qquad
    \\mu = \\mathrm{clip}(\\mu_{max} - \\epsilon,\\ \\mu_{min},\\ \\mu_{max}),

with :math:`\\sigma_i` the posterior standard deviation of the torque the model predicts
along the current motion (:meth:`.Identifier.prediction_std`) and :math:`\\bar r_i` the
RMS residual of the model on the last samples (:meth:`.Identifier.residual_rms`): a
wide posterior *or* a model that does not
predict the measured torque both keep μ low. Before ``min_rows`` rows per joint the
margin is :math:`\\mu_{min}` whatever the numbers say. This is the residual- and
covariance-driven margin of the identification issue, chosen over a robust set (a
per-grid-point ellipsoid bound) because it costs one small solve per update, not one
per grid point, and because the residual also catches what the covariance cannot:
unmodelled effects.

The residual counts only the part the measurement noise does not explain,
:math:`\\bar r_i = \\sqrt{\\max(r_i^2 - \\nu_i^2, 0)}`, with :math:`\\nu_i` the RMS noise
of the rows propagated from the noise of the measured q that the identifier's fit finds
(:meth:`.Identifier.noise_rms`): quantisation averages out in the least squares, so it
must not stop a model the data determine, while a structured misfit (a lag, an
unmodelled effect) still does.

The same evidence decides whether the identified model is used at all
(:meth:`MarginRule.trusted`): only once every joint has ``adopt_rows`` rows, its
unexplained residual is below ``trust`` × :math:`\\tau^{max}_i` and so is ``sigmas``
× its posterior standard deviation (the covariance's evidence, with the rows weighted by
their noise); until then the controller keeps
the last trusted model (at first its own estimate). A measurement the identifier cannot
explain (a lagging velocity estimate, unmodelled dynamics) so leaves the controller as
it would be without adaptation, never with a model fitted to the error.

Except where the model in use is worse. An absolute bound alone can leave the controller
on its own estimate, far off, while the tracking error grows: on a plant the identifier
cannot model to 1 % of the limits (an unmodelled effect, armature), no identified model
would ever be adopted, however much better it explains the data. So a model is also
trusted when, on the same recent rows, it explains no joint worse than the model in use
(its unexplained residual and ``sigmas`` standard deviations at most that model's, or
the bound), and at least one joint the model in use misses (above the bound) it explains
with at most ``improvement`` × that model's residual, its deviations below that too: the
evidence says it is the better model. Not on every joint: the joints whose prediction
the evidence leaves uncertain (:meth:`MarginRule.unsure`: ``sigmas`` standard deviations
above both the bound and the residual of the model in use) keep the estimate's own rows
in the adopted model and are not asked. A joint the motion does not determine, held at
rest in stiction (its torque anywhere within ±f_c), would otherwise veto every model. On
a TALOS arm whose Coulomb friction (1 N·m on 3 and 6.6 N·m wrist joints) was known to
±50 %, the wrist, which the circle does not move, kept the identified model out for the
whole run (its prediction's 3σ at 4-12 % of the wrist's limits): 0.042 rad of error with
an unmodelled 0.9 kg payload, the shoulder at its torque bound and no step saturated.
The adopted model keeps the estimate's own rows on the joints it does not explain better
(:func:`tsctl.identification.adaptive.own_joints`). Its residual is charged against its
margin (above), so the plan keeps the reserve the remaining error needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .checks import number


@dataclass(frozen=True)
class MarginRule:
    """Parameters of the margin rule (module doc).

    Attributes
    ----------
    low:
        :math:`\\mu_{min}`, the margin without evidence.
    high:
        :math:`\\mu_{max}`, the margin of a well-identified model.
    sigmas:
        k, standard deviations of the torque prediction charged against the margin.
    min_rows:
        Rows per joint before the evidence counts (:meth:`MarginRule.enough`: every
        joint with rows; a joint between a stick and motion, at neither, has none).
    trust:
        Largest residual RMS, relative to :math:`\\tau^{max}`, of a model that is used.
    adopt_rows:
        Rows per joint before an identified model is used.
    release:
        Once a model is in use, the identified models stay trusted up to ``release`` ×
        ``trust`` (hysteresis: a noisy residual near the threshold must not switch the
        model and the margin back and forth).
    per_joint:
        Count the rows per moving joint (:meth:`enough`) instead of in total. Off by
        default: on the Panda payload case it keeps the model untrusted while a joint
        the motion barely shakes gathers rows (optimum ratio 0.65 against 0.92).
    rise:
        Fastest rise of μ [1/s] (it falls at once): a plan widens towards the limits
        over a second or so, not at the first update that trusts a model.
    improvement:
        A model that leaves at most this fraction of the model in use's unexplained
        residual is trusted too (module doc).
    """

    low: float = 0.7
    high: float = 0.95
    sigmas: float = 3.0
    min_rows: int = 200
    trust: float = 0.01
    adopt_rows: int = 50
    release: float = 2.0
    rise: float = 0.25
    per_joint: bool = False
    improvement: float = 0.5

    def __post_init__(self) -> None:
        number("margin low", self.low, 0.0, 1.0, low_open=True)
        number("margin high", self.high, self.low, 1.0)
        number("margin sigmas", self.sigmas, 0.0)
        number("margin min_rows", self.min_rows, 0.0, integer=True)
        number("margin adopt_rows", self.adopt_rows, 0.0, integer=True)
        number("margin trust", self.trust, 0.0, low_open=True)
        number("margin release", self.release, 1.0)
        number("margin rise [1/s]", self.rise, 0.0, low_open=True)
        number("margin improvement", self.improvement, 0.0, 1.0, low_open=True)

    @staticmethod
    def unexplained(residual_rms: np.ndarray, noise_rms: np.ndarray) -> np.ndarray:
        r"""The residual the measurement noise :math:`\nu` does not explain [N·m].

        :math:`\bar r_i = \sqrt{\max(r_i^2 - \nu_i^2, 0)}` (module doc).
        """
        return np.sqrt(np.maximum(residual_rms ** 2 - noise_rms ** 2, 0.0))

    def enough(self, rows: np.ndarray, needed: int, moving: np.ndarray | None = None) -> bool:
        """Whether the rows so far are ``needed`` per joint.

        ``rows`` (n,): rows per joint so far. With :attr:`per_joint`, every moving joint
        needs ``needed`` (``moving`` (n,) bool: the joints with rows among the recent
        samples, default those with any; a joint with none, neither moving at one sign nor
        resting, is not asked for any); else their total needs ``needed`` × n.
        """
        rows = np.asarray(rows)
        if not self.per_joint:
            return bool(rows.sum() >= needed * rows.size)
        moving = rows > 0 if moving is None else np.asarray(moving, dtype=bool)
        return bool(moving.any() and np.all(rows[moving] >= needed))

    def trusted(self, residual_rms: np.ndarray, torque_limit: np.ndarray, rows: np.ndarray,
                noise_rms: np.ndarray | float = 0.0, std: np.ndarray | float = 0.0,
                in_use: bool = False, moving: np.ndarray | None = None,
                residual_in_use: np.ndarray | None = None) -> bool:
        """Whether an identified model with these residuals may be used (module doc).

        ``rows`` (n,): rows per joint, ``moving`` the joints with recent rows
        (:meth:`enough` of ``adopt_rows``); ``in_use``: an identified model is already
        in use (the bound is ``release`` × ``trust``); ``residual_in_use`` (n,): the
        model in use's residual on the same rows [N·m], for the relative test.
        """
        if not self.enough(rows, self.adopt_rows, moving):
            return False
        noise = np.asarray(noise_rms)
        mine, spread = self.unexplained(residual_rms, noise), self.sigmas * np.asarray(std)
        bound = self.trust * torque_limit * (self.release if in_use else 1.0)
        if np.all(mine <= bound) and np.all(spread <= bound):
            return True
        if residual_in_use is None:
            return False
        theirs = self.unexplained(np.asarray(residual_in_use), noise)
        better = np.maximum(self.improvement * theirs, bound)
        sure = ~self.unsure(std, torque_limit, noise, in_use, residual_in_use)
        gains = sure & (theirs > bound) & (mine <= better) & (spread <= better)
        return bool(np.all((mine <= np.maximum(theirs, bound))[sure]) and np.any(gains))

    def unsure(self, std: np.ndarray | float, torque_limit: np.ndarray,
               noise_rms: np.ndarray | float = 0.0, in_use: bool = False,
               residual_in_use: np.ndarray | None = None) -> np.ndarray:
        """(n,) bool: the joints whose predicted torque the evidence does not pin down.

        ``sigmas`` × the prediction's standard deviation above the trust bound and above
        the unexplained residual of the model in use (``residual_in_use``; ``None``: the
        bound alone). An adopted model keeps the estimate's own rows on these joints
        (:meth:`tsctl.identification.adaptive.Adaptation.compute`), and they do not
        decide whether it is trusted (:meth:`trusted`).
        """
        bound = self.trust * torque_limit * (self.release if in_use else 1.0)
        spread = self.sigmas * np.broadcast_to(np.asarray(std, dtype=float), bound.shape)
        if residual_in_use is not None:
            theirs = self.unexplained(np.asarray(residual_in_use), np.asarray(noise_rms))
            bound = np.maximum(theirs, bound)
        return np.asarray(spread > bound)

    def margin(self, std: np.ndarray, residual_rms: np.ndarray, torque_limit: np.ndarray,
               rows: np.ndarray, noise_rms: np.ndarray | float = 0.0,
               moving: np.ndarray | None = None) -> float:
        """μ for the given evidence (module doc); ``rows``, ``moving`` as :meth:`trusted`."""
        if not self.enough(rows, self.min_rows, moving):
            return self.low
        r = self.unexplained(residual_rms, np.asarray(noise_rms))
        eps = float(np.max((self.sigmas * std + r) / torque_limit))
        return float(np.clip(self.high - eps, self.low, self.high))
