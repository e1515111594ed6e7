"""The controllers: their laws, gains and steady-state compliance K (docs/method.md §3)."""

from motorcap.control.controller import (
    CONTROLLERS,
    Controller,
    ControllerKind,
    controller_with_gains,
    default_controller,
)

__all__ = ["CONTROLLERS", "Controller", "ControllerKind", "controller_with_gains", "default_controller"]
