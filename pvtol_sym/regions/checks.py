"""The outcome of a certificate's exact checks, shared by every certificate format."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["CheckResult"]


@dataclass
class CheckResult:
    """Outcome of the exact checks: ``verified`` iff every check passed."""

    kind: str
    checks: list[tuple[str, bool, str]] = field(default_factory=list)

    @property
    def verified(self) -> bool:
        return bool(self.checks) and all(ok for _, ok, _ in self.checks)

    @property
    def failed(self) -> list[str]:
        return [name for name, ok, _ in self.checks if not ok]

    def add(self, name: str, ok: bool, detail: str = "") -> bool:
        self.checks.append((name, ok, detail))
        return ok

    def as_dict(self) -> dict[str, object]:
        return {
            "verified": self.verified,
            "checks": [{"name": n, "passed": ok, "detail": d} for n, ok, d in self.checks],
        }
