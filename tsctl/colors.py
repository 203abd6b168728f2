"""One colour per controller, the same in the PNG figures and the Meshcat/HTML viewer.

The paper's two controllers have fixed colours (classical red, time-scaling blue, as the
figures always had); any other controller takes the next colour of :data:`SPARE` in
the order the run lists it. Colours are RGB in [0, 1] (matplotlib's ``tab:`` palette).
"""

from __future__ import annotations

from collections.abc import Sequence

RGB = tuple[float, float, float]

FIXED: dict[str, RGB] = {
    "classical": (0.839, 0.153, 0.157),  # tab:red
    "time-scaling": (0.122, 0.467, 0.706),  # tab:blue
}
SPARE: tuple[RGB, ...] = (
    (0.173, 0.627, 0.173),  # tab:green
    (0.580, 0.404, 0.741),  # tab:purple
    (0.549, 0.337, 0.294),  # tab:brown
    (0.737, 0.741, 0.133),  # tab:olive
    (0.090, 0.745, 0.812),  # tab:cyan
    (0.890, 0.467, 0.761),  # tab:pink
)
GRAY: RGB = (0.498, 0.498, 0.498)  # tab:gray, once the spare colours are used up


def controller_colors(names: Sequence[str]) -> dict[str, RGB]:
    """A colour per controller name: fixed for the paper's two, then :data:`SPARE` in order."""
    spare = iter(SPARE)
    return {n: FIXED[n] if n in FIXED else next(spare, GRAY) for n in names}
