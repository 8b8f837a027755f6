"""The options of a sphere fit, their bounds, and the error that names a bad one."""

from __future__ import annotations


class SpheresError(ValueError):
    """Bad input of the sphere fit; the message names the option and the valid values."""


#: bounds of the tolerance M [m]
TOLERANCE_MIN, TOLERANCE_MAX = 0.005, 0.2
#: the tolerance when neither tolerance nor per_link is given [m]
DEFAULT_TOLERANCE = 0.04
#: the most spheres on one link (per_link's upper bound; a tolerance that needs more is an error)
MAX_PER_LINK = 32
#: the seed of every random draw (surface samples, fresh samples, configurations) unless one is given
DEFAULT_SEED = 0


def check_options(tolerance: float | None, per_link: int | None) -> None:
    """Refuse a tolerance outside [:data:`TOLERANCE_MIN`, :data:`TOLERANCE_MAX`], a ``per_link`` outside
    [1, :data:`MAX_PER_LINK`], and both at once."""
    if tolerance is not None and per_link is not None:
        raise SpheresError("--tolerance and --per-link: give one of them (a tolerance, or a number of spheres per "
                           "link)")
    if tolerance is not None and (isinstance(tolerance, bool) or not isinstance(tolerance, (int, float))
                                  or not TOLERANCE_MIN <= tolerance <= TOLERANCE_MAX):
        raise SpheresError(f"--tolerance: must be a number of metres in [{TOLERANCE_MIN:g}, {TOLERANCE_MAX:g}], got "
                           f"{tolerance!r}")
    if per_link is not None and (isinstance(per_link, bool) or not isinstance(per_link, int)
                                 or not 1 <= per_link <= MAX_PER_LINK):
        raise SpheresError(f"--per-link: must be a whole number of spheres in [1, {MAX_PER_LINK}], got {per_link!r}")
