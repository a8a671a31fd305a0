"""Stage 1's echo sample (docs/image-engine.md §2d): the echo model's volumes of dB codes
(diffuse, specular, haze: husp.cases.format.echo) sampled on the view's plane, or through
the tissue's sampling map, trilinearly **in power**, and coded back.

In power, not in codes: a trilinear sum of the codes is the logarithmic mean of the
corners' powers, so a sheet thinner than a voxel (a septum, a sheath, a bone's cortex, 20
dB over its neighbours) kept 0.3-0.4 of its power half a voxel off the centres, and the
formed image drew less tissue than the build had stored. Each corner's code is its linear
power (husp.cases.format.echo.code_to_power_lut), the eight are weighted, and the sum is
coded back (power_to_code: the build's rounding). An echo that is coherent (the specular
echo of the interfaces: the render time adds its field, with no speckle) is summed in
amplitude instead: its field adds, not its power (a sheet one voxel thick keeps its
integral amplitude, which in power it would exceed by a third). The later stages read codes
as before
(the anisotropy adds dB to them, husp.scanner.beyond extends them, the look-ups take their
amplitude), or, for a volume no later stage changes (the specular echo, the haze), the
sum's amplitude itself: no code, and no look-up after.

`engine` "fast": the three volumes in one compiled pass (husp_echo_sample.c,
husp.cases.kernel.echo_sample), which also says which pixels lie in the data; else the
reference: each volume's power (made once, float32) resliced by scipy and coded back.
"""

from __future__ import annotations

import numpy as np

from husp.cases import kernel
from husp.cases.format.echo import code_to_amplitude_lut, code_to_power_lut, power_to_code
from husp.cases.reslice import plane_to_index, reslice
from husp.cases.volume import Volume
from husp.tissue.warp import warped_reslice


class EchoSampler:
    """The echo volumes of one case (one grid), sampled in power."""

    def __init__(self, volumes: list[Volume], engine: str | None = None):
        if not volumes:
            raise ValueError("the echo sample needs at least one volume")
        self.volumes, self.engine = volumes, engine
        # the reference's, made when first asked
        self._powers: list[Volume] | None = None
        self._amplitudes: list[Volume] | None = None

    def powers(self) -> list[Volume]:
        """Each volume's linear power (float32, the same grid): the reference samples
        these."""
        if self._powers is None:
            lut = code_to_power_lut()
            self._powers = [Volume(lut[v.data], v.origin, v.spacing, v.directions)
                            for v in self.volumes]  # fmt: skip
        return self._powers

    def amplitudes(self) -> list[Volume]:
        """Each volume's linear amplitude (float32): the reference samples a coherent echo
        in these."""
        if self._amplitudes is None:
            lut = code_to_amplitude_lut()
            self._amplitudes = [Volume(lut[v.data], v.origin, v.spacing, v.directions)
                                for v in self.volumes]  # fmt: skip
        return self._amplitudes

    def fast(self) -> bool:
        return kernel.check_engine(self.engine) == "fast" and kernel.echo_sample_supports(
            [v.data for v in self.volumes]
        )

    def sample(
        self,
        plane: np.ndarray,
        width: int,
        height: int,
        at: tuple[np.ndarray, np.ndarray] | None = None,
        inside: np.ndarray | None = None,
        coded: int | None = None,
        in_amplitude: tuple[int, ...] = (),
    ) -> list[np.ndarray]:
        """[each volume's (height, width) image] on `plane` (image pixel -> recording mm),
        at each pixel's own place or at the map's points `at` ((u, v) float images): the
        first `coded` volumes (None: all) as uint8 codes, the others as float32 amplitudes,
        those numbered in `in_amplitude` summed in amplitude (a coherent echo); 0 outside
        the grid. `inside` ((height, width) bool, or None): set where the pixel
        lies in the grid, by the compiled pass only (the caller tests itself otherwise;
        it is left unset by the reference)."""
        n = len(self.volumes) if coded is None else coded
        if self.fast():
            a = plane_to_index(self.volumes[0], plane)
            data = [v.data for v in self.volumes]
            if at is None:
                return kernel.echo_sample_plane(data, a, width, height, inside=inside, coded=n,
                                                in_amplitude=in_amplitude)  # fmt: skip
            return kernel.echo_sample(data, a, *at, inside=inside, coded=n,
                                      in_amplitude=in_amplitude)  # fmt: skip
        if any(not n <= k < len(self.volumes) for k in in_amplitude):
            raise ValueError(f"echo sample: in_amplitude {in_amplitude}: volumes not coded only")
        out = []
        for k in range(len(self.volumes)):
            linear = k in in_amplitude
            vol = self.amplitudes()[k] if linear else self.powers()[k]
            if at is None:
                s = reslice(vol, plane, width, height, order=1, engine="reference")
            else:
                s = warped_reslice(vol, plane, at[0], at[1], order=1, engine="reference")
            if linear:
                out.append(s.astype(np.float32))
            else:
                out.append(power_to_code(s) if k < n else np.sqrt(s, dtype=np.float32))
        return out
