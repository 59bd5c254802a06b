"""The digital side of the sampled-data loop, shared by the linear and the nonlinear plant.

:class:`SampledController` is the controller a loop asks for the torque at every sample: the
encoder, the rate filter, the strain-gauge chain, the disturbance and gauge-noise streams (drawn
in one seeded order, so a member sees the same numbers whichever plant it flies), the law
(``u = u_r - g1 (theta - theta_r) - g2 (theta' - theta_r') - g3 (rq - rq_r)``) and the torque
limit. :class:`ImpulseSchedule` cuts a control period at the substeps impulses hit. The plants
(:func:`~slewopt.loop.simulate.simulate_loop`, exact matrix exponentials for a batch;
:func:`~slewopt.loop.nonlinear.simulate_loop_nonlinear`, CVODES member by member) only propagate
between samples.
"""

from __future__ import annotations

import numpy as np

from slewopt.loop.laws import Reference
from slewopt.loop.sensors import quantize

__all__ = ["ImpulseSchedule", "SampledController", "control_law"]


def control_law(gains: np.ndarray, ref: tuple, theta_m, rate_m, rq_m) -> np.ndarray:
    """The paper's law on measured signals: ``u_r - g1 (theta_m - theta_r) - g2 (rate_m -
    theta_r') - g3 (rq_m - rq_r)`` per member (``gains`` of shape (batch, 3), ``ref`` the
    reference's ``(u_r, theta_r, theta_r', rq_r)`` at the sample)."""
    u_r, th_r, w_r, rq_r = ref
    return u_r - (gains[:, 0] * (theta_m - th_r) + gains[:, 1] * (rate_m - w_r)
                  + gains[:, 2] * (rq_m - rq_r))


class SampledController:
    """Measurement chain, noise streams, law and saturation of a batch of loops.

    Parameters
    ----------
    config : LoopConfig
        The digital loop (sensors, disturbance, torque limit, seed, duration).
    gains : ndarray, shape (members, 3)
        ``[g1, g2, g3]`` of the members this controller runs (SI).
    reference : Reference
        The law's reference, or a batch of references (one column per member of the batch).
    theta0 : ndarray, shape (members,)
        Hub angles at ``t = 0`` (the rate filter starts at rest there).
    rq0 : ndarray or None
        Root quantity at ``t = 0`` with zero torque (``None``: the plant has no gauge output).
    batch : int, optional
        Size of the batch whose random streams are drawn (default: ``members``).
    member : int, optional
        Run only this member of the batch (its column of the streams and of a reference
        batch); ``None``: all of them.
    """

    def __init__(self, config, gains: np.ndarray, reference: Reference, theta0: np.ndarray,
                 rq0: np.ndarray | None, *, batch: int | None = None,
                 member: int | None = None) -> None:
        self.config = config
        self.gains = np.atleast_2d(np.asarray(gains, float))
        P = self.gains.shape[0]
        batch = P if batch is None else batch
        n_ref = len(reference) if hasattr(reference, "profiles") else None
        if n_ref is not None and n_ref != batch:
            raise ValueError(f"reference batch of {n_ref} profiles for {batch} members: one per "
                             "member")
        self.member = member
        self.K, self.m = config.n_samples, config.substeps
        sens = self.sens = config.sensors
        self.has_rq = rq0 is not None
        self.ref_all = [np.asarray(v, float) for v in reference.at(np.arange(self.K)
                                                                  * config.dt)]
        self.rate_state = (sens.rate.initial_state(quantize(theta0, sens.encoder_resolution))
                           if sens.rate is not None else None)
        self.gauge_state = sens.gauge.initial_state(np.zeros(P)) if sens.gauge is not None \
            else None
        self.exact_rq = self.has_rq and sens.gauge is None and sens.gauge_noise == 0
        self.rq_meas = np.array(rq0, float) if self.exact_rq else np.zeros(P)
        self.gauge_noise = self.has_rq and sens.gauge_noise > 0
        # with g3 = 0 for every member the gauge reading is multiplied by zero: skip the filter
        self.run_gauge = (self.has_rq and (sens.gauge is not None or self.gauge_noise)
                          and bool(np.any(self.gains[:, 2] != 0)))
        # random numbers of a period, in the order the loop consumes them: the disturbance, then
        # one gauge-noise sample per substep; drawn for many periods at once (the same stream)
        self.n_d = 1 if config.disturbance_sigma > 0 else 0
        self.n_rand = self.n_d + (self.m if self.gauge_noise else 0)
        self.P_rand = 1 if config.common_noise else batch
        self.chunk = max(1, min(self.K, 2**20 // max(1, self.n_rand * self.P_rand)))
        self.rng = np.random.default_rng(config.seed)
        seeds = getattr(config, "member_seeds", None)
        if seeds is not None and len(seeds) != batch:
            raise ValueError(f"member_seeds: {len(seeds)} seeds for {batch} members")
        # one generator per member (its noise whatever the batch): a member alone draws its own
        self.member_rngs = (None if seeds is None else [
            np.random.default_rng(v)
            for v in (seeds if member is None else seeds[member:member + 1])])
        self.rand = np.empty((0, self.n_rand, self.P_rand))
        self.rr = np.zeros((self.n_rand, 1))
        self.d = np.zeros(P)

    def _ref(self, v: np.ndarray, k: int):
        if v.ndim == 1:
            return v[k]
        return v[k] if self.member is None else v[k, self.member:self.member + 1]

    def command(self, k: int, theta: np.ndarray, rate: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """The control at sample ``k`` from the hub angle and rate there: ``(u, w)``, the
        saturated torque and the torque with the disturbance."""
        sens, cfg = self.sens, self.config
        theta_m = quantize(theta, sens.encoder_resolution)
        if sens.rate is not None:
            rate_m, self.rate_state = sens.rate.step(self.rate_state, theta_m)
        else:
            rate_m = np.array(rate, float)
        ref = tuple(self._ref(v, k) for v in self.ref_all)
        u = np.clip(control_law(self.gains, ref, theta_m, rate_m, self.rq_meas),
                    -cfg.u_max, cfg.u_max)
        if self.n_rand:
            if k % self.chunk == 0:
                size = (min(self.chunk, self.K - k), self.n_rand)
                self.rand = (self.rng.standard_normal((*size, self.P_rand))
                             if self.member_rngs is None else
                             np.stack([g.standard_normal(size) for g in self.member_rngs],
                                      axis=-1))
            rr = self.rand[k % self.chunk]
            if self.member is not None and self.P_rand > 1 and self.member_rngs is None:
                rr = rr[:, self.member:self.member + 1]
            self.rr = rr
            if self.n_d:
                self.d = cfg.disturbance_sigma * rr[0]
        return u, u + self.d

    def read_gauges(self, rq: np.ndarray) -> None:
        """The root quantity at the period's substeps, shape (members, substeps): the gauge
        chain's reading for the next sample."""
        if self.exact_rq:
            self.rq_meas = np.array(rq[:, -1], float)
        elif self.run_gauge:
            sens = self.sens
            for i in range(rq.shape[1]):
                rq_s = rq[:, i] + (sens.gauge_noise * self.rr[self.n_d + i]
                                   if self.gauge_noise else 0.0)
                if sens.gauge is not None:
                    self.rq_meas, self.gauge_state = sens.gauge.step(self.gauge_state, rq_s)
                else:
                    self.rq_meas = rq_s


class ImpulseSchedule:
    """Impulses ``(time, magnitude)`` applied at the start of the substep that contains them.

    Parameters
    ----------
    impulses : sequence of (float, float)
        Times [s] and hub-rate impulses of the loop.
    h : float
        Substep length [s].
    """

    def __init__(self, impulses, h: float) -> None:
        self.items = sorted(impulses)
        self.h = h
        self.next = 0

    def _due(self, t_start: float) -> bool:
        return self.next < len(self.items) and self.items[self.next][0] < t_start + self.h - 1e-12

    def pop_due(self, t_start: float) -> list[float]:
        """Magnitudes of the impulses in the substep starting at ``t_start`` (in time order)."""
        out = []
        while self._due(t_start):
            out.append(self.items[self.next][1])
            self.next += 1
        return out

    def segment_end(self, j0: int, i: int, substeps: int) -> int:
        """End (exclusive) of the segment of substeps from ``i`` in the period starting at
        substep ``j0``: the next substep an impulse hits, or the period's end."""
        e = i + 1
        while e < substeps and not self._due((j0 + e) * self.h):
            e += 1
        return e
