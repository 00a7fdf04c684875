"""The command line the held-out diagnostics of this folder share (``first_pullout.py``,
``gap_acceptance.py``): agents as ``[NAME=]MODEL``, the held-out episodes and their first seed, a JSON
output."""

from __future__ import annotations

import argparse
from pathlib import Path


def parser(doc: str, agent_help: str) -> argparse.ArgumentParser:
    """An argument parser with ``--agent`` (repeatable), ``--episodes``, ``--seed`` and ``--out``; the
    module docstring ``doc`` gives its description (first paragraph) and epilog."""
    p = argparse.ArgumentParser(description=doc.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=doc)
    p.add_argument("--agent", action="append", required=True, metavar="[NAME=]MODEL", help=agent_help)
    p.add_argument("--episodes", type=int, default=200, help="held-out episodes (default 200)")
    p.add_argument("--seed", type=int, default=3_000_000, help="first episode seed (default 3000000)")
    p.add_argument("--out", type=Path, help="write the results as JSON here")
    return p


def agents(p: argparse.ArgumentParser, args: argparse.Namespace, baseline: bool = False
           ) -> list[tuple[str, str]]:
    """(name, spec) of every ``--agent``: a model file that exists (named after its run folder unless
    named), or with ``baseline`` also the rule-based driver; stops with a parser error otherwise, and
    on ``--episodes`` < 1."""
    if args.episodes < 1:
        p.error(f"--episodes must be >= 1, got {args.episodes}")
    specs = []
    for item in args.agent:
        name, _, path = item.rpartition("=")
        if baseline and path == "baseline":
            specs.append((name or "rule-based driver", path))
            continue
        if not Path(path).is_file():
            p.error(f"--agent {item}: no file {path}")
        specs.append((name or Path(path).parent.name, path))
    return specs
