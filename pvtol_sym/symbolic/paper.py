"""The paper as printed: loads ``data/paper_equations.toml`` (the transcription) into typed records."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from functools import cache
from importlib.resources import files

__all__ = ["PrintedEquation", "equation_number", "printed_equations"]


@dataclass(frozen=True)
class PrintedEquation:
    """One numbered equation exactly as printed (see the TOML file's header for the fields)."""

    id: str
    where: str
    latex: str
    kind: str
    sides: tuple[str, ...] = ()
    derived: str | None = None
    printed: str | None = None
    defines: str | None = None
    assume: tuple[str, ...] = ()
    context: str = "open"
    definition: bool = False  # defines a name or states the model (reported as `definition` when consistent)
    law: tuple[str, ...] = ()  # [ul1, ul2] as this printed control law
    at: tuple[str, ...] = ()  # substitutions that belong to the statement itself
    extra: dict[str, object] = field(default_factory=dict)


def equation_number(eq_id: str) -> int:
    """``"eq24"`` -> 24."""
    return int(eq_id.removeprefix("eq"))


_KNOWN = {"where", "latex", "kind", "sides", "derived", "printed", "defines", "assume", "context", "definition",
          "law", "at"}


@cache
def printed_equations() -> tuple[PrintedEquation, ...]:
    """All transcribed equations, in the paper's order."""
    data = tomllib.loads(files("pvtol_sym.symbolic").joinpath("data/paper_equations.toml").read_text(encoding="utf-8"))
    out = []
    for eq_id, d in data.items():
        if d["kind"] not in {"identity", "value", "claim"}:
            raise ValueError(f"{eq_id}: unknown kind {d['kind']!r}")
        out.append(
            PrintedEquation(
                id=eq_id,
                where=d["where"],
                latex=d["latex"],
                kind=d["kind"],
                sides=tuple(d.get("sides", ())),
                derived=d.get("derived"),
                printed=d.get("printed"),
                defines=d.get("defines"),
                assume=tuple(d.get("assume", ())),
                context=d.get("context", "open"),
                definition=bool(d.get("definition", False)),
                law=tuple(d.get("law", ())),
                at=tuple(d.get("at", ())),
                extra={k: v for k, v in d.items() if k not in _KNOWN},
            )
        )
    return tuple(sorted(out, key=lambda e: equation_number(e.id)))
