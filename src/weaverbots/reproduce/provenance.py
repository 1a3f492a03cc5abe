"""Where every setting of the study comes from: the paper's words (with the line
of the seed text) or MODEL.md's reconstruction (with its section)."""

from __future__ import annotations

from dataclasses import dataclass

from ..params import defaults


@dataclass(frozen=True)
class Source:
    """One setting: its value and where it comes from."""

    name: str
    value: str
    stated: bool  #: stated in the paper (True) or reconstructed (False)
    quote: str = ""  #: the paper's words
    line: int | None = None  #: line of the seed text
    model: str = ""  #: the MODEL.md section of the reconstruction


def sources(overrides: dict | None = None, sensitivity_robots: int = 12) -> list[Source]:
    """Every parameter and scenario of the study, with ``overrides`` shown as used."""
    d = {**defaults(), **(overrides or {})}

    def v(name):
        val = d[name]
        text = str(val).lower() if isinstance(val, bool) else f"{val:g}" if isinstance(val, float) else str(val)
        return text + (" (overridden)" if overrides and name in overrides else "")

    return [
        Source("trials", "500 per point", True, "The value of each point on the graphs is the averaged value out "
               "of 500 trials with the same set of parameters", 710),
        Source("n0", v("n0"), True, "with the finish criterion that at least 3 robots simultaneously work at "
               "the \"soft\" edge", 297, "1"),
        Source("leaf2", "[1]*14 + [2]", False, "Parameters used: 14 \"hard\" edges\" and 1 \"soft\" edge", 299,
               "7 (the units 1 and 2 and N = 15)"),
        Source("s1, s2, s3 levels and ratios", "3, 4, 7 levels; 8:1, 8:1, 18:1", True,
               "from 3, 4 to 7 levels, but also in terms of the maximum ratio between the \"easiest\" and the "
               "\"hardest\" objects: 8:1 in the first 2 cases, and 18:1 in the 3rd case", 729),
        Source("s1-s4 state units", "see `weaverbots scenarios`", False, "", None,
               "7 (the figure titles that listed them were lost with the figures)"),
        Source("s4", "6 levels, 5 best objects of 15", False, "Scenario 4: The objects have 6 different levels "
               "of difficulties and number of \"best\" objects is many", 885, "7"),
        Source("N (objects)", "15", False, "In this simulation, object 12 is the \"best\" one", 627,
               "2, 7 (the paper's Fig. 9 has at least 12 objects)"),
        Source("layout", "leaf (headline), shuffled, fixed random orders", False,
               "And the orders that objects are distributed around the circular border of the working "
               "environments were randomly chosen", 737, "2 (leaf); the fixed reading is the paper's words"),
        Source("robots", "3..20", False, "the exploring rule often requires from 15 to 18 robots ... only needs "
               "12 robots ... just 10 robots", 753, "7"),
        Source("capacity", v("capacity"), False, "", None, "2"),
        Source("s_time, f_time, w_time, b_time", f"{v('s_time')}, {v('f_time')}, {v('w_time')}, {v('b_time')}",
               False, "Each state of the robots lasts a certain number of time steps", 562, "3"),
        Source("release_interval", v("release_interval"), False, "", None, "3"),
        Source("time_limit", v("time_limit"), False, "flexibly customize every parameters of the simulation run "
               "from wait-time, time-limit, number of robots", 616, "4"),
        Source("alpha (Figs. 10-13)", v("alpha"), False, "All graphs shown above are simulation results with "
               "some particular values of alpha and KeBase", 811, "5 (the paper's optimum: line 830)"),
        Source("ke_base (Figs. 10-13)", v("ke_base"), False, "KeBase will take 1 value in the range from 0 to "
               "180", 504, "5 (the range is stated; the value used is not)"),
        Source("Figs. 14-15 robots", str(sensitivity_robots), False, "", None,
               "8 (the study's choice; Figs. 14-15 also at 16 robots)"),
        Source("reset_wait", v("reset_wait"), False, "", None, "3 (variant)"),
        Source("rvb_on_equal", v("rvb_on_equal"), False, "if all currently working robots are located at the best "
               "objects, this means the ratio Rv = 1, then the next robot ... will explore widely", 800,
               "5 (variant)"),
    ]
