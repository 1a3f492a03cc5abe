"""``weaverbots firmware``: the decision rule as C for a robot, configured for the chosen parameters."""

from __future__ import annotations


import typer
from ..errors import ParameterError, WeaverbotsError
from ._common import OneRule, StudyFolder, app, console, int_option, parse_sets


def controller_config(rule: str, sectors: int, sets: list[str]):
    """The firmware configuration of ``rule`` on ``sectors`` sectors with ``--set`` applied."""
    from ..firmware.generate import CONTROLLER_PARAMETERS, configure, rule_code
    from ..params import Params

    rule_code(rule)  # before the parameters: their check would list every registered rule
    changes = parse_sets(sets)
    for name, value in changes.items():
        if name not in CONTROLLER_PARAMETERS:
            raise ParameterError(name, value, "it is the task's or the swarm's, not a parameter of the robot's "
                                              f"controller; allowed: {', '.join(CONTROLLER_PARAMETERS)}")
    return configure(Params(state_units=(1.0,) * sectors, rule=rule, robots=1, **changes))


@app.command("firmware")
def firmware_cmd(
    rule: OneRule = ["rvb"],
    set_: list[str] = typer.Option([], "--set", metavar="NAME=VALUE",
                                   help="A parameter of the controller (alpha, ke_base, w_time, ...). Repeatable."),
    sectors: str = typer.Option("15", "--sectors", metavar="N", help="Objects around the border (the scan's sectors), 1..254."),
    out: StudyFolder = None,
    sizes: bool = typer.Option(False, "--sizes",
                               help="Compile the library and print its sizes (host -Os; Cortex-M0+ where "
                                    "arm-none-eabi-gcc is installed)."),
) -> None:
    """The decision rule as C99 for a robot's microcontroller, proven equal to the simulator (docs/firmware.md).

    --rule is random, local, exploring, rvb or an adaptive rule with a C form
    (default rvb). --out DIR writes the C library, weaverbots_config.h, a host
    test harness and an example sketch into the folder (new, or one it wrote).
    """
    rule = rule[0] if rule else "rvb"
    from ..firmware.generate import RULE_CODES, check_out, measure_sizes, write_firmware

    n = int_option("sectors", sectors, 1, 254)
    config = controller_config(rule, n, set_)  # a value given is checked first: the line names it
    if out is None and not sizes:
        raise WeaverbotsError("firmware: nothing to do; allowed: --out DIR (write the files), --sizes, or both")
    if out is not None:
        check_out(out)  # before any work: nothing is written into a folder it may not use
        write_firmware(config, out)
        console.print(f"wrote {out}: weaverbots.h, weaverbots.c, weaverbots_config.h (rule {rule}, {n} sectors), "
                      "weaverbots_test.c (host harness), weaverbots_robot/ (example sketch)", soft_wrap=True)
        if config.rule_code == RULE_CODES["rvb"]:
            console.print(f"fixed point: the C heading is within {config.max_heading_error():.2g} of a sector "
                          "of the model's; decisions closer than that to a half-way point may differ", soft_wrap=True)
    if sizes:
        measured, skipped = measure_sizes(config)
        for line in measured:
            console.print(line.line(), soft_wrap=True)
        for line in skipped:
            console.print(f"not measured: {line}", soft_wrap=True)
