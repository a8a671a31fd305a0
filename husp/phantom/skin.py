"""The skin's echo: a bright, even entry echo over a darker, mixed dermis.

Where the beam enters the skin, the coupling gel meets the keratinised epidermis and,
under it, the dense collagen of the papillary dermis: layers parallel to the surface that
echo coherently across the beam, the "entry echo". Below it the reticular dermis's collagen
bundles run parallel to the surface among less dense tissue: a mixed, darker layer down to
the subcutaneous fat (docs/phantom.md §3 cites the sources). Measured on the real scan
BoneUltrasound_L14 (docs/phantom.md §8, the tenth tuning), the entry echo is not a speckle:
its grey varies by 2.5-3.1 dB across a row at its peak where a speckle's varies by 5.6 dB,
and it is the tissue's, not the probe's (it changes from frame to frame with the tissue
under it, and rises to its peak 0.35 mm under the probe's own flat echo). The model draws
it as a Rician echo:

- a coherent part, one phase across the beam (an interface, `coherent_entry_echo`): it is
  added where the interfaces' echo goes, the specular field, so the image formed at render
  time (husp.scanner), which adds that field without speckle, draws it coherent too;
- a diffuse part, a speckle (`add_skin_echo`, in the scattering field), `ENTRY_K` times
  weaker in power after the beam;
- both with the flat-topped depth profile `entry_profile` placed at each voxel's exact
  depth under a skin surface with a gentle microrelief (`RELIEF_MM` over `RELIEF_CORR_MM`:
  the skin's furrows and papillae), so the band is not the voxel grid's, and a strength
  that varies slowly along the skin (a lognormal texture of `ENTRY_TEXTURE_DB`, correlated
  over `ENTRY_TEXTURE_MM`);
- the dermis under it scatters at `DERMIS_LEVEL` of the skin's backscatter, with sparse
  short bright collagen bundles parallel to the surface (`BUNDLE_*`).

Everything is drawn from seeded generators, so it is reproducible.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from husp.phantom import textures

#: the entry echo's depth profile below the skin's surface (entry_profile): its middle and
#: half-width (mm) and the order of its flat top (exp(-u^(2n) / 2)): flat from 0.1 to 0.7 mm
#: under the surface, as the real band, 0.77 mm thick with a plateau of 0.4 mm under the
#: probe's echo (docs/phantom.md §8, the tenth tuning)
ENTRY_DEPTH_MM, ENTRY_HALF_MM, ENTRY_ORDER = 0.4, 0.36, 6
#: its RMS amplitude at its peak after the beam, re unit speckle (its brightness, a gain
#: choice: the real band's grey, 119, at the wrist's presets; 118-121 on its slabs), and
#: the power of its coherent part over its diffuse part's there (the Rician K factor: the
#: real band varies by 2.5-3.1 dB across a row at its peak, a Rician of K 3-6 by 3.8-2.6 dB,
#: a speckle by 5.6)
ENTRY_LEVEL, ENTRY_K = 9.0, 3.0
#: its strength along the skin: lognormal SD (dB) and correlation FWHM (mm): the real band's
#: mean over 4 mm of the footprint varies by 5-7.5 grey, about 1.2 dB
ENTRY_TEXTURE_DB, ENTRY_TEXTURE_MM = 1.2, 4.0
#: the skin surface's microrelief: depth SD (mm) and correlation FWHM (mm)
RELIEF_MM, RELIEF_CORR_MM = 0.05, 1.0
#: the dermis's diffuse scatter re the skin's backscatter (amplitude): the real scan's grey
#: under its entry echo, 65-80 0.1-0.4 mm below it, a speckle (its SD 25-30 grey)
DERMIS_LEVEL = 0.5
#: the dermis's collagen bundles: share of its volume, level re unit speckle, length (mm),
#: and the length their echo keeps its phase over (mm)
BUNDLE_SHARE, BUNDLE_LEVEL, BUNDLE_MM, BUNDLE_PHASE_MM = 0.12, 2.5, 1.2, 0.7
#: the salt of the entry echo's own generator (its microrelief and texture, drawn the same
#: for its two parts)
_ENTRY_SALT = 0x5E1F


def entry_profile(depth_mm):
    """The entry echo's amplitude down the skin (1 over its middle): exp(-u^(2n) / 2), u the
    distance from ENTRY_DEPTH_MM over ENTRY_HALF_MM, n ENTRY_ORDER: flat over the middle,
    falling to half at 0.97 of the half-width each side."""
    u = (np.asarray(depth_mm) - ENTRY_DEPTH_MM) / ENTRY_HALF_MM
    return np.exp(-0.5 * (u * u) ** ENTRY_ORDER)


def _entry_geometry(own, layer, grid, box, seed: int, label: int):
    """(voxel indices of `own`, each one's depth under the relief-rough skin surface (mm),
    the strength texture there): the same for both parts of the entry echo (their own
    generator, seeded by the synthesis's seed and the skin's label)."""
    idx = np.nonzero(own)
    ds = grid.spacing_mm
    _, depth, _ = layer.local(grid, box)
    depth = np.broadcast_to(depth, own.shape)[idx]
    rng = np.random.default_rng([seed, label, _ENTRY_SALT])
    nx, ny = own.shape[0], own.shape[1]
    relief = _smooth_field(rng, (nx, ny), RELIEF_CORR_MM / ds) * RELIEF_MM
    sd = ENTRY_TEXTURE_DB / (20.0 / np.log(10.0))
    tex = np.exp(sd * _smooth_field(rng, (nx, ny), ENTRY_TEXTURE_MM / ds) - 0.5 * sd * sd)
    return idx, depth - relief[idx[0], idx[1]], tex[idx[0], idx[1]]


def add_skin_echo(sub, own, layer, grid, box, rng, seed: int, label: int) -> None:
    """The skin's scatter on its voxels `own` of the scattering field `sub` (the layer's box,
    diffuse speckle at the skin's backscatter already in it), in place: the dermis, its
    bundles and the entry echo's diffuse part (its coherent part is coherent_entry_echo's).
    `rng` the skin's own generator; `seed`, `label` seed the entry echo's geometry."""
    if not own.any():
        return
    ds = grid.spacing_mm
    idx, d, tex = _entry_geometry(own, layer, grid, box, seed, label)
    n = len(idx[0])
    iq = rng.standard_normal((n, 2)).astype(np.float32) * np.float32(np.sqrt(0.5))
    diffuse = ENTRY_LEVEL / np.sqrt(ENTRY_K + 1.0)
    entry = (diffuse * entry_profile(d) * tex) * (iq[:, 0] + 1j * iq[:, 1])
    # the dermis below the entry echo: diffuse scatter with a few collagen bundles, short
    # sheets parallel to the surface, coherent along them
    nx, ny = own.shape[0], own.shape[1]
    phase = textures.coherent_phase_field(rng, (nx, ny), BUNDLE_PHASE_MM / ds)
    below = d > ENTRY_DEPTH_MM
    f = ndimage.gaussian_filter(
        rng.standard_normal(own.shape).astype(np.float32),
        (BUNDLE_MM / 2.3548 / ds, BUNDLE_MM / 2.3548 / ds, 0.5),
    )[idx]
    bundle = below & (f > np.quantile(f, 1.0 - BUNDLE_SHARE))
    sub[idx] = sub[idx] * np.float32(DERMIS_LEVEL) + entry.astype(np.complex64)
    sub[tuple(i[bundle] for i in idx)] += (
        np.complex64(BUNDLE_LEVEL) * phase[idx[0][bundle], idx[1][bundle]]
    )


def coherent_entry_echo(own, layer, grid, box, seed: int, label: int, beam_sigma_vox):
    """(voxel indices of `own`, the entry echo's coherent part there): a real amplitude, one
    phase across the beam, before the beam, divided by the beam's gain on it (coherent_gain,
    `beam_sigma_vox` the beam's SDs in voxels at the entry's depth) so that after the beam
    its power is ENTRY_K times the diffuse part's, the two summing to ENTRY_LEVEL^2."""
    idx, d, tex = _entry_geometry(own, layer, grid, box, seed, label)
    level = ENTRY_LEVEL * np.sqrt(ENTRY_K / (ENTRY_K + 1.0))
    gain = coherent_gain(beam_sigma_vox, grid.spacing_mm)
    return idx, (level / gain * entry_profile(d) * tex).astype(np.float32)


def coherent_gain(beam_sigma_vox, voxel_mm: float) -> float:
    """The amplitude gain of the energy-normalised Gaussian beam (SDs in voxels: x, y, z)
    at the middle of a sheet of one phase, uniform across the beam, whose amplitude down the
    beam is entry_profile on the voxel grid of `voxel_mm`: sqrt(2 sqrt(pi) s) across each
    lateral axis (the normalised kernel's sum) and the normalised axial kernel's sum over
    the profile along it. Diffuse scatter gains 1 (its power is kept)."""
    sx, sy, sz = (max(float(v), 1e-6) for v in beam_sigma_vox)
    k = 2.0 * np.sqrt(np.pi)
    n = int(np.ceil(4.0 * sz))
    h = np.exp(-0.5 * (np.arange(-n, n + 1) / sz) ** 2)
    h /= np.sqrt((h * h).sum())
    axial = float((h * entry_profile(ENTRY_DEPTH_MM + np.arange(-n, n + 1) * voxel_mm)).sum())
    return float(np.sqrt(k * sx) * np.sqrt(k * sy) * axial)


def _smooth_field(rng, shape, fwhm_px: float) -> np.ndarray:
    """A unit-SD Gaussian random field over `shape` correlated over `fwhm_px` (wrapped)."""
    f = ndimage.gaussian_filter(rng.standard_normal(shape), fwhm_px / 2.3548, mode="wrap")
    return f / max(float(f.std()), 1e-12)


def junction_impedance(zmap: np.ndarray, skin_mask: np.ndarray) -> np.ndarray:
    """The impedance map `zmap` (x, y, z) with each skin column given the impedance of what
    lies under the skin: the dermis-fat junction sends back no coherent echo. Fat lobules
    reach up into the reticular dermis between fibrous septa, so the impedance passes from
    the dermis's to the fat's over a good part of a millimetre, many wavelengths (0.13 mm at
    12 MHz): a taper that long reflects almost nothing coherent (a linear one over L by
    |sinc(2 k L)|, under -30 dB for L = 0.6 mm). The specular term (bmode) has no carrier
    phase, so it summed the graded passage coherently, as a bright, even layer 0.6 mm thick
    under the entry echo that drew the entry echo's band down into it (docs/phantom.md §8,
    the tenth tuning); the junction's echo is the dermis's and the fat's scatter."""
    cols = skin_mask.any(axis=2)
    if not cols.any():
        return zmap
    nz = zmap.shape[2]
    last = nz - 1 - np.argmax(skin_mask[:, :, ::-1], axis=2)  # the skin's last voxel
    below = np.take_along_axis(zmap, np.minimum(last + 1, nz - 1)[:, :, None], axis=2)
    out = zmap.copy()
    out[skin_mask] = np.broadcast_to(below, zmap.shape)[skin_mask]
    return out
