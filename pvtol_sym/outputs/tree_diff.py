"""Compare a freshly regenerated output tree with a committed one, and say how to update it.

SymForce's compare-or-update pattern: regeneration goes to a temporary folder, every file is compared byte
for byte, and a stale file is shown as a unified diff (text) or by its hashes (binary), followed by the one
command that updates the committed tree.
"""

from __future__ import annotations

import difflib
import hashlib
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["UPDATE_COMMAND", "TreeDiff", "compare_trees", "read_tree"]

#: The command that brings ``generated/`` up to date (then commit it).
UPDATE_COMMAND = "pvtol-sym all"


def read_tree(root: Path) -> dict[str, bytes]:
    """Relative POSIX path -> bytes, for every file below ``root``."""
    root = Path(root)
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _text(data: bytes) -> list[str] | None:
    if b"\0" in data:
        return None
    try:
        return data.decode("utf-8").splitlines(keepends=True)
    except UnicodeDecodeError:
        return None


@dataclass(frozen=True)
class TreeDiff:
    """How a fresh tree differs from a committed one (empty lists: identical)."""

    missing: list[str] = field(default_factory=list)  # committed but not regenerated
    extra: list[str] = field(default_factory=list)  # regenerated but not committed
    changed: list[str] = field(default_factory=list)
    details: dict[str, str] = field(default_factory=dict)  # changed file -> unified diff or hash line

    @property
    def identical(self) -> bool:
        return not (self.missing or self.extra or self.changed)

    def report(self, max_lines: int = 60, committed_name: str = "generated") -> str:
        """A readable account: every difference, a diff per changed file (cut at ``max_lines``), the fix."""
        if self.identical:
            return f"{committed_name}/ is up to date"
        out = [f"{committed_name}/ is out of date with the code:"]
        out += [f"  missing from the regeneration: {n}" for n in self.missing]
        out += [f"  new, not committed: {n}" for n in self.extra]
        for n in self.changed:
            lines = self.details[n].splitlines()
            out.append(f"  changed: {n}")
            out += ["    " + line for line in lines[:max_lines]]
            if len(lines) > max_lines:
                out.append(f"    ... ({len(lines) - max_lines} more diff lines)")
        out.append(f"to update: {UPDATE_COMMAND}   (then commit {committed_name}/)")
        return "\n".join(out)


def compare_trees(fresh: dict[str, bytes], committed: dict[str, bytes]) -> TreeDiff:
    """Compare two trees read by :func:`read_tree`."""
    changed = sorted(n for n in set(fresh) & set(committed) if fresh[n] != committed[n])
    details: dict[str, str] = {}
    for n in changed:
        a, b = _text(committed[n]), _text(fresh[n])
        if a is None or b is None:
            ha, hb = (hashlib.sha256(x).hexdigest()[:16] for x in (committed[n], fresh[n]))
            details[n] = f"binary: committed {len(committed[n])} B sha256 {ha}..., fresh {len(fresh[n])} B {hb}..."
        else:
            details[n] = "".join(difflib.unified_diff(a, b, f"committed/{n}", f"fresh/{n}", n=2))
    return TreeDiff(
        missing=sorted(set(committed) - set(fresh)),
        extra=sorted(set(fresh) - set(committed)),
        changed=changed,
        details=details,
    )
