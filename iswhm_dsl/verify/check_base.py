"""The base class of a verification check and the exception a check raises when it cannot run."""
from __future__ import annotations

import argparse

from iswhm_dsl.verify.context import VerifyContext, VerifyOptions
from iswhm_dsl.verify.findings import Finding, Location, Rule


class SkipCheck(Exception):
    """Raised by a check that cannot run on this input; the message says why."""


class Check:
    """Base class of a named check. Subclasses set ``name``, ``title``, ``rules`` and ``run``."""

    name: str = ""
    title: str = ""
    rules: tuple[Rule, ...] = ()
    needs_valid_model: bool = True     # skip when the model breaks its invariants
    needs_circuit: bool = False        # skip when the circuit is unusable

    def enabled(self, options: VerifyOptions) -> bool:
        """Whether the check runs with these options (bounds and tables run only when asked for)."""
        return True

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        """Add the check's own command-line options (checks with options override)."""

    @classmethod
    def options_from_args(cls, args: argparse.Namespace) -> dict:
        """Values for ``VerifyOptions.extra`` taken from parsed arguments."""
        return {}

    def rule(self, code: str) -> Rule:
        for r in self.rules:
            if r.code == code:
                return r
        raise KeyError(f"{self.name}: no rule {code}")

    def finding(self, code: str, message: str, location: Location | None = None, hint: str = "",
                severity: str | None = None) -> Finding:
        rule = self.rule(code)
        return Finding(code, severity or rule.severity, self.name, message, location or Location(),
                       hint or "")

    def run(self, ctx: VerifyContext) -> list[Finding]:  # pragma: no cover - abstract
        raise NotImplementedError


