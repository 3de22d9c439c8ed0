"""``pandahrc``: entry point; each verb lives in its own module with ``register(subparsers)``."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from typing import NoReturn

from pandahrc.bags.errors import BagError
from pandahrc.cli.errors import CliError, fail
from pandahrc.cli.verbs import register_modules

#: modules that add verbs; optional ones are skipped when their package is absent
VERB_MODULES = (
    "pandahrc.cli.run",
    "pandahrc.cli.param",
    "pandahrc.cli.topic",
    "pandahrc.cli.node",
    "pandahrc.cli.service",
    "pandahrc.cli.scenario",
    "pandahrc.cli.bench",
    "pandahrc.cli.bag",
    "pandahrc.cli.report",
    "pandahrc.cli.irlc",
    "pandahrc.cli.interactive",
    "pandahrc.cli.sim",
)


DESCRIPTION = (
    "pHRC controller nodes for a MuJoCo-simulated Franka Emika Panda at 1 kHz on ROS 2: run nodes, "
    "reconfigure them, run the thesis scenarios, record and replay MCAP bags, benchmark. "
    "`pandahrc VERB -h` shows a verb's usage."
)


class OneLineParser(argparse.ArgumentParser):
    """argparse whose usage errors are one line on stderr (exit code 2) like every other refusal;
    ``-h`` still prints the usage. Sub-command parsers are made of this class too."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} ({self.prog} -h shows the usage)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="pandahrc", description=DESCRIPTION)
    register_modules(parser.add_subparsers(dest="verb", required=True), VERB_MODULES)
    return parser


def _interruptible() -> None:
    """Let SIGINT stop this command even when it was started with SIGINT ignored (a shell without
    job control starts background commands so, and they hand it on): a launcher, the soak or a
    test stops a node process with SIGINT, as ``ros2 launch`` does."""
    if (
        threading.current_thread() is threading.main_thread()
        and signal.getsignal(signal.SIGINT) == signal.SIG_IGN
    ):
        signal.signal(signal.SIGINT, signal.default_int_handler)


def main(argv: list[str] | None = None) -> int:
    from pandahrc.ros.environment import configure_dds_environment

    _interruptible()
    configure_dds_environment()
    parser = build_parser()
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # here, where a reader that went away is answered below
        return code
    except CliError as exc:
        return fail(str(exc), exc.code)
    except BagError as exc:  # a bag that cannot be used as asked (e.g. a --record path that exists)
        return fail(str(exc))
    except BrokenPipeError:
        # the reader of stdout went away (`pandahrc topic echo ... | head`): stop quietly, as a
        # Unix filter does, and keep the interpreter's final flush from raising again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except (ValueError, OSError) as exc:
        # a value or a file the library refused, with its reason (every validation raises
        # ValueError); the traceback is for developers
        if os.environ.get("PANDAHRC_TRACEBACK"):
            raise
        return fail(f"{exc} (PANDAHRC_TRACEBACK=1 shows where)")
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
