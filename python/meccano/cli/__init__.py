"""The ``meccano`` command line: one module per subcommand, each with ``add_parser`` and ``run``."""
from __future__ import annotations

import argparse
import sys

from .. import __version__
from .._core import MeccanoError
from . import batch as batch_cmd
from . import check as check_cmd
from . import compare as compare_cmd
from . import heat as heat_cmd
from . import mesh as mesh_cmd
from . import param as param_cmd
from . import polycube as polycube_cmd
from . import quality as quality_cmd
from . import smooth as smooth_cmd
from . import tspline as tspline_cmd

# In the order of the pipeline: intake, map, mesh, then the tools around it.
COMMANDS = [check_cmd, param_cmd, polycube_cmd, mesh_cmd, batch_cmd, smooth_cmd, quality_cmd, compare_cmd, heat_cmd, tspline_cmd]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="meccano", description="Tetrahedral meshing by the meccano method.")
    p.add_argument("--version", action="version", version=f"meccano {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for cmd in COMMANDS:
        cmd.add_parser(sub)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except MeccanoError as e:
        print(f"meccano {args.command}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"meccano {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        # Ctrl-C is the user's choice, not a failure to explain with a traceback.
        print(f"meccano {args.command}: interrupted", file=sys.stderr)
        return 130
