"""The local Earth fields at the paper's lab in Salamanca, Spain, in the NED frame.

Geomagnetic field: NOAA WMM2025 at epoch 2026.0 for 40.96° N, 5.66° W, ~0.8 km, as computed
in ../shared/reference/msk-reference.md §5 (checked there against IGRF-14):
F = 45 171 nT, H = 25 483 nT, Z (down) = 37 297 nT, inclination 55.66°, declination −0.02°.
Gravity: the WGS84 normal-gravity (Somigliana) formula at that latitude with the free-air
correction for the height, ≈ 9.800 m/s².
"""

from dataclasses import dataclass

import numpy as np

#: Earth rotation rate, rad/s (WGS84). Not sensed by the model (0.004 °/s at most): see docs.
EARTH_RATE = 7.292115e-5


@dataclass(frozen=True)
class Site:
    name: str
    latitude_deg: float
    longitude_deg: float
    height_m: float
    #: Horizontal intensity, downward component (µT) and declination (deg, east positive).
    horizontal_ut: float
    down_ut: float
    declination_deg: float

    @property
    def field_ned(self) -> np.ndarray:
        """The geomagnetic field [H_N, H_E, H_D] in µT."""
        d = np.radians(self.declination_deg)
        return np.array(
            [self.horizontal_ut * np.cos(d), self.horizontal_ut * np.sin(d), self.down_ut]
        )

    @property
    def total_intensity_ut(self) -> float:
        return float(np.hypot(self.horizontal_ut, self.down_ut))

    @property
    def inclination_deg(self) -> float:
        return float(np.degrees(np.arctan2(self.down_ut, self.horizontal_ut)))

    @property
    def gravity(self) -> float:
        """Normal gravity (m/s²): WGS84 Somigliana formula plus free-air correction."""
        s2 = np.sin(np.radians(self.latitude_deg)) ** 2
        g0 = 9.7803253359 * (1 + 0.00193185265241 * s2) / np.sqrt(1 - 0.00669437999013 * s2)
        return float(g0 - 3.086e-6 * self.height_m)

    @property
    def gravity_ned(self) -> np.ndarray:
        return np.array([0.0, 0.0, self.gravity])


#: The paper's lab (WMM2025, epoch 2026.0; msk-reference.md §5).
SALAMANCA = Site(
    name="Salamanca, Spain (WMM2025, 2026.0)",
    latitude_deg=40.96,
    longitude_deg=-5.66,
    height_m=800.0,
    horizontal_ut=25.483,
    down_ut=37.297,
    declination_deg=-0.02,
)
