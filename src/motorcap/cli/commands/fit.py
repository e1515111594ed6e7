"""``motorcap fit``: the speed-accuracy fit of a trials table (a module of its own, so that it
loads no robot, dynamics or closed-loop code)."""

from __future__ import annotations

import argparse

import numpy as np

from motorcap.capability.fit import fit_speed_accuracy
from motorcap.cli.output import print_json, say
from motorcap.exceptions import InvalidParameterError
from motorcap.report.fit import fit_summary, format_fit
from motorcap.tables import text_values
from motorcap.trials.io import read_trials


def cmd_fit(args: argparse.Namespace) -> None:
    table = read_trials(args.file)
    if "saturated" in table.columns and not args.keep_saturated:
        sat = np.isin([v.lower() for v in text_values(table["saturated"])], ("true", "1"))
        if sat.all():
            raise InvalidParameterError("--keep-saturated", False, f"every trial of {args.file} saturated its "
                                        "torques, where d = a + c rho^2 does not hold; pass --keep-saturated to fit "
                                        "them anyway, or slower trials")
        if sat.any():
            say(f"left out {int(sat.sum())} trials that saturated their torques (d = a + c rho^2 does not hold "
                "there); --keep-saturated keeps them")
            table = table.take(~sat)
    fit = fit_speed_accuracy(table, linear_term=args.linear_term, source=str(args.file))
    p = len(fit.model.parameters)
    thin = fit.params["axis"][fit.params["n"] <= p]
    if thin.size:
        groups = int((thin == thin[0]).sum())
        say(f"warning: {groups} group(s) have no more trials than the fit's {p} parameters: "
            "the curve passes through them, so no R², standard error or interval can be given; measure more speeds")
    print_json(fit_summary(fit, str(args.file))) if args.json else print(format_fit(fit))
