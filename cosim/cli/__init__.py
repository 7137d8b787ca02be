"""The ``cosim`` command (``cosim COMMAND --help`` for the options of each)::

    cosim build [NAME ...]             build the registered FMUs into build/fmus (cached)
    cosim run SCENARIO                 run a scenario: all its variants, or one
    cosim validate SCENARIO            check a scenario against its FMUs without running it
    cosim export SCENARIO --ssp F      write a scenario as an SSP 1.0 package
    cosim info FMU                     an FMU's variables (causality, units, dependencies, items)
    cosim sweep SCENARIO --grid ...    a grid or samples of parameter values, on Dask
    cosim tune STUDY                   tune gains (Optuna on Dask), validate, write tune.md
    cosim analyze SCENARIO             linearised loops: stability and margins before running
    cosim calibrate                    identify the F/T tool parameters gamma in co-simulation
    cosim report paper                 run the paper's experiments and write the report
    cosim hil run|serve|netem          hardware-in-the-loop: the bench, the DCP slave emulator, the fault relay

Errors are one line each on stderr with a non-zero exit code and no traceback
(``COSIM_DEBUG=1`` shows tracebacks for developers).

One module per command, each with its handler and ``register(sub)`` that adds its parser;
:data:`COMMANDS` lists them in the order ``cosim --help`` shows them. Adding a command is a
module here and a name in that list.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys

from ..errors import CosimError, InfrastructureError, ScenarioError, UsageError
from . import (analyze, build, calibrate, export, hil, identify, info, replay, report, run, status,
               sweep, tune, validate)

COMMANDS = [build, run, validate, export, sweep, tune, analyze, calibrate, identify, report, info,
            status, replay, hil]


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cosim", description="FMI 2.0 and 3.0 co-simulation of an "
                                "underwater manipulator under robust admittance control")
    p.add_argument("-v", "--verbose", action="store_true", help="log FMU messages (INFO)")
    sub = p.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.register(sub)
    return p


def _not_a_reported_error(record: logging.LogRecord) -> bool:
    return not (record.levelno >= logging.ERROR and record.name.startswith("cosim.fmu"))


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    if not args.verbose:
        # an FMU's error message is part of the run's error, which the command reports as its
        # one line; warnings still show (-v shows everything)
        for handler in logging.getLogger().handlers:
            if getattr(handler, "stream", None) is sys.stderr:  # the terminal's, not a capture
                handler.addFilter(_not_a_reported_error)
    try:
        return args.func(args)
    except ScenarioError as e:
        for line in e.problems:
            print(f"error: {line}", file=sys.stderr)
        return 2
    except UsageError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except InfrastructureError as e:
        print(f"error: {e}", file=sys.stderr)
        return 4
    except CosimError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as e:  # SIGINT, or SIGTERM deferred as one (cosim/run_files.py)
        print("interrupted", file=sys.stderr)
        return 128 + int(getattr(e, "signum", None) or signal.SIGINT)
    except BrokenPipeError:  # output piped into e.g. head, which has closed it
        sys.stderr.close()
        return 0
    except Exception as e:  # a bug of ours: still one line, unless debugging
        if os.environ.get("COSIM_DEBUG"):
            raise
        print(f"error: internal error: {type(e).__name__}: {e} (set COSIM_DEBUG=1 for the "
              "traceback)", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
