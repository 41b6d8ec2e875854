"""``bagbot learners``: list the registered learners and where they come from."""

from __future__ import annotations

import argparse
import json

from bagbot import registry


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``bagbot learners`` and its sub-commands."""
    parser = subparsers.add_parser("learners", help="list and inspect learners")
    sub = parser.add_subparsers(dest="learners_command", metavar="COMMAND")
    listing = sub.add_parser("list", help="list registered learners")
    listing.add_argument("--json", action="store_true", help="print JSON")
    listing.set_defaults(func=run_list)
    parser.set_defaults(func=lambda args: parser.print_help() or 2)


def run_list(args: argparse.Namespace) -> int:
    """Print name, description and providing distribution of each learner."""
    entries = list(registry.default_plugins().learners)
    if args.json:
        rows = [
            {"name": e.name, "description": e.description, "provider": e.provider}
            for e in entries
        ]
        print(json.dumps(rows, indent=2))
        return 0
    width = max([len(e.name) for e in entries] + [4])
    pwidth = max([len(e.provider) for e in entries] + [8])
    print(f"{'name':<{width}}  {'provider':<{pwidth}}  description")
    for e in entries:
        print(f"{e.name:<{width}}  {e.provider:<{pwidth}}  {e.description}")
    return 0
