"""Units: the one place where lengths, forces, masses and inertias change units.

A zrp arm carries its units (``length``, ``force``). Time is always seconds, so mass is
force*s^2/length and inertia force*length*s^2 (the paper's lb-in-s^2). SI is m, N, kg, kg m^2.
"""

from __future__ import annotations

from dataclasses import dataclass

STANDARD_GRAVITY = 9.80665  # m/s^2, defines weight -> mass

#: metres per unit of length
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "in": 0.0254, "ft": 0.3048}
#: newtons per unit of force (1 lbf = 0.45359237 kg * 9.80665 m/s^2, exact)
FORCE_UNITS = {"N": 1.0, "lbf": 0.45359237 * STANDARD_GRAVITY}


@dataclass(frozen=True)
class Units:
    """Length and force units of an arm description (time is seconds)."""

    length: str = "m"
    force: str = "N"

    def __post_init__(self):
        if self.length not in LENGTH_UNITS:
            raise ValueError(
                f"unknown length unit {self.length!r}; valid: {sorted(LENGTH_UNITS)}"
            )
        if self.force not in FORCE_UNITS:
            raise ValueError(f"unknown force unit {self.force!r}; valid: {sorted(FORCE_UNITS)}")

    @property
    def is_si(self) -> bool:
        return self.length == "m" and self.force == "N"

    # Factors that multiply a value in these units to give SI.
    @property
    def length_to_si(self) -> float:
        return LENGTH_UNITS[self.length]

    @property
    def force_to_si(self) -> float:
        return FORCE_UNITS[self.force]

    @property
    def mass_to_si(self) -> float:
        """force*s^2/length -> kg."""
        return self.force_to_si / self.length_to_si

    @property
    def inertia_to_si(self) -> float:
        """force*length*s^2 -> kg m^2."""
        return self.force_to_si * self.length_to_si

    @property
    def torque_to_si(self) -> float:
        """force*length -> N m."""
        return self.force_to_si * self.length_to_si

    @property
    def standard_gravity(self) -> float:
        """Standard gravity in length/s^2 (386.0886 in/s^2 for inches)."""
        return STANDARD_GRAVITY / self.length_to_si


SI = Units()
