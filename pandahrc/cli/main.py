"""``pandahrc``: entry point; each verb lives in its own module with ``register(subparsers)``."""

from __future__ import annotations

import argparse
import os
import sys

from pandahrc.cli.errors import CliError, fail
from pandahrc.cli.verbs import register_modules

#: modules that add verbs; optional ones are skipped when their package is absent
VERB_MODULES = (
    "pandahrc.cli.run",
    "pandahrc.cli.param",
    "pandahrc.cli.topic",
    "pandahrc.cli.service",
    "pandahrc.cli.scenario",
    "pandahrc.cli.bench",
    "pandahrc.cli.bag",
    "pandahrc.cli.report",
    "pandahrc.cli.irlc",
    "pandahrc.cli.interactive",
    "pandahrc.cli.sim",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pandahrc", description=__doc__)
    register_modules(parser.add_subparsers(dest="verb", required=True), VERB_MODULES)
    return parser


def main(argv: list[str] | None = None) -> int:
    from pandahrc.ros.environment import configure_dds_environment

    configure_dds_environment()
    parser = build_parser()
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        return int(args.func(args) or 0)
    except CliError as exc:
        return fail(str(exc), exc.code)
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
