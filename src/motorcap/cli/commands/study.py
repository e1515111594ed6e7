"""``motorcap reproduce`` and ``study``: run a whole study and write its report."""

from __future__ import annotations

import argparse

from motorcap._io import check_output_folder, claim, written_by
from motorcap.cli.early import study_of
from motorcap.cli.output import print_json, say, steps_bar
from motorcap.report.figures import all_figures
from motorcap.report.write import write_report
from motorcap.study.pipeline import STEPS, run_study
from motorcap.study.spec import Study


def run(study: Study, args: argparse.Namespace, by: str = "") -> None:
    """Run ``study`` with a progress bar and write its report to ``--out`` (marked as written by
    the command ``by``)."""
    out = args.out
    check_output_folder(out, args.force)  # fail before the computation, not after it
    with claim(out), steps_bar(study.name, len(STEPS) + 10) as bar:
        def step(name: str) -> None:
            bar.set_postfix_str(name)
            bar.update(1)

        result = run_study(study, progress=step, compiling=args.started, budget=getattr(args, "aside", None))
        for note in result.choices:  # every line names its robot, as the other commands' do
            head, sep, rest = note.partition(": ")
            named = sep and " " not in head and head != "warning"  # "panda: target G = ...": a ranked robot's
            name, text = (head, rest) if named else (result.robot.name, note)
            say(f"{name}: " + (text if text.startswith(("warning:", "chose")) else f"chose {text}"))
        for note in result.measured.notes if result.measured else ():
            say(f"{result.robot.name}: {note}")
        bar.total = len(STEPS) + len(all_figures(result)) + 1
        s = write_report(result, out, force=args.force, progress=step, by=by, svg=args.svg)
    if args.json:
        print_json({"out": str(out), "verdicts": s["verdicts"], "figures": s["figures"]})
    else:
        count = sum(name.endswith(".png") for name in s["figures"])
        print(f"report written to {out}/report.html ({count} figures{' as PNG and SVG' if args.svg else ''}, "
              "summary.json, trials.csv)")
        print(s["verdicts"].get("text", ""))


def cmd_reproduce(args: argparse.Namespace) -> None:
    """The paper's study; a report folder an earlier ``reproduce`` wrote is replaced (whole, once
    the new one is written), as running the README's first line twice expects."""
    if not args.force and written_by(args.out) == "reproduce":
        args.force = True
        say(f"replacing the report that an earlier `motorcap reproduce` wrote in {args.out}")
    run(study_of(args), args, by="reproduce")


def cmd_study(args: argparse.Namespace) -> None:
    run(study_of(args), args)
