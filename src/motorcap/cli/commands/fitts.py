"""``motorcap fitts``: the human data's Fitts analysis (a module of its own, so that it loads no
robot, dynamics or closed-loop code)."""

from __future__ import annotations

import argparse

from motorcap.cli.output import print_json
from motorcap.human.datasets import human_conditions
from motorcap.human.fitts import analyse_fitts
from motorcap.report.human import fitts_summary, format_fitts


def cmd_fitts(args: argparse.Namespace) -> None:
    conditions, source = human_conditions(args.csv, args.dataset)
    analysis = analyse_fitts(conditions, source)
    print_json(fitts_summary(analysis, source)) if args.json else print(format_fitts(analysis))
