"""The probe's own clock mapped onto the host's, to take the serial line's jitter out of the
pose stamps.

Each pose is stamped with the host clock when it arrives; a probe's ATTITUDE also carries
its own time (t_us since the daemon started). The arrival stamp is the probe's time plus
the clocks' offset plus the delay on the way (USB, the kernel, a busy host: from a
millisecond to hundreds of them when the machine is loaded); the delay is never negative,
so the least delayed poses show the offset. It is taken as the lowest (host - probe) in
each window of WINDOW_S, interpolated between windows (the clocks drift apart slowly), and
each pose is restamped at its probe time plus that offset. A probe clock that goes back
(the probe was re-plugged, the daemon restarted) starts a new stretch, fitted on its own.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from husp.capture.poses import PoseSample

WINDOW_S = 2.0


def _offsets(host: np.ndarray, probe: np.ndarray) -> np.ndarray:
    d = host - probe
    edges = np.arange(probe[0], probe[-1] + WINDOW_S, WINDOW_S)
    centres, lows = [], []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        inside = (probe >= a) & (probe < b)
        if inside.any():
            k = np.argmin(np.where(inside, d, np.inf))
            centres.append(probe[k])
            lows.append(d[k])
    if len(centres) == 1:
        return np.full(len(probe), lows[0])
    return np.interp(probe, centres, lows)


def restamp_on_probe_clock(samples: list[PoseSample]) -> list[PoseSample]:
    """The samples with their host stamps replaced by their probe times on the host clock
    (samples without a probe time are returned as they are)."""
    if len(samples) < 2 or any(s.t_probe_s is None for s in samples):
        return samples
    host = np.array([s.t_host_s for s in samples])
    probe = np.array([s.t_probe_s for s in samples], dtype=float)
    out = host.copy()
    starts = [0, *(np.nonzero(np.diff(probe) < 0)[0] + 1), len(probe)]
    for a, b in zip(starts[:-1], starts[1:], strict=True):
        out[a:b] = probe[a:b] + _offsets(host[a:b], probe[a:b])
    return [dataclasses.replace(s, t_host_s=float(t)) for s, t in zip(samples, out, strict=True)]
