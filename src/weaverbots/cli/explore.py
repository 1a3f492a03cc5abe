"""``weaverbots explore``: the model in a web page on this machine (Panel, on 127.0.0.1).

The options give the page's first view; everything can be changed on the
page. Examples::

    weaverbots explore                                    # s3, exploring vs rvb, 3..20 robots
    weaverbots explore --scenario s1 --rule local,rvb --set alpha=0.5 --no-browser --port 8000
    weaverbots --plugin my_rule.py explore --rule my_rule,rvb
"""

from __future__ import annotations

import typer

from ._common import Engine, Quiet, Rules, Seed, Workers, app, console, int_option, note, parse_set_item


@app.command("explore")
def explore_cmd(
    scenario: str = typer.Option("s3", "--scenario", metavar="NAME_OR_FILE",
                                 help="Built-in scenario or a .toml file to start from."),
    rule: Rules = [],
    robots: str = typer.Option("3..20", "--robots", metavar="SPEC",
                               help="Robot counts to start from: 3..20, 4,8,12, 3..20:2."),
    trials: str = typer.Option("200", "--trials", metavar="N", help="Trials per point to start from."),
    seed: Seed = "0",
    set_: list[str] = typer.Option([], "--set", metavar="NAME=VALUE",
                                   help="Start with a parameter changed; lists in brackets: "
                                        "state_units=[1,1,4,8]. Repeatable."),
    port: str = typer.Option("5006", "--port", metavar="N", help="Port on 127.0.0.1 (0: any free port)."),
    no_browser: bool = typer.Option(False, "--no-browser", help="Do not open a web browser; only print the address."),
    engine: Engine = None,
    workers: Workers = None,
    quiet: Quiet = False,
) -> None:
    """Explore the model in a web page: curves that redraw as you change parameters, trials, the sweep line.

    Serves a local web app on 127.0.0.1 (no network, no CDN) and prints its
    address; Ctrl-C stops it. Every input is checked as the other commands
    check their options. Needs Panel: pip install 'weaverbots[explore]'.
    """
    from ..engines import DEFAULT_ENGINE
    from ..errors import ParameterError
    from ..explore import Form, serve
    from ..explore.settings import DEFAULT_RULES

    port_number = int_option("port", port, 0, 65535)
    values = {}
    for item in set_:
        name, text = parse_set_item(item)
        if name in ("rule", "robots"):
            raise ParameterError(name, text, f"set with --{name}, not with --set {name}=...; allowed: --{name} alone")
        values[name] = text
    form = Form(scenario, tuple(rule) or DEFAULT_RULES, robots, trials, str(seed), values)
    serve(form, port=port_number, open_browser=not no_browser, engine=DEFAULT_ENGINE if engine is None else engine,
          workers=workers, announce=lambda line: console.print(line, soft_wrap=True))
    note("explorer stopped")
