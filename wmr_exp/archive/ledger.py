"""What ``--verify`` found about each file of an archive: checked, failed, not verified, or a record.

Every file the manifest lists starts unaccounted for; a check marks what it covered. A file no
check covered is, at the end, "not verified": the verifier never vouches for a file by default.
A *record* says where and when something was made (the packing machine's environment, Hydra's
runtime record, a traceback): nothing can re-derive it, so it is named as such and shown, and it
does not decide the verdict; everything else must be checked for ``verify: OK``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .guard import shown


@dataclass
class Ledger:
    """Per archive file: how it was checked, why it failed, why it was not verified, what it records."""

    files: set[str] = field(default_factory=set)
    checked: dict[str, str] = field(default_factory=dict)
    failed: dict[str, list[str]] = field(default_factory=dict)
    unchecked: dict[str, str] = field(default_factory=dict)
    records: dict[str, str] = field(default_factory=dict)

    def ok(self, name: str, how: str) -> None:
        """``name`` was re-derived or compared (``how``); a failure or a gap elsewhere wins."""
        if name in self.files and name not in self.failed and name not in self.unchecked:
            self.checked.setdefault(name, how)

    def fail(self, name: str, why: str) -> None:
        self.checked.pop(name, None)
        self.unchecked.pop(name, None)
        self.records.pop(name, None)
        if why not in self.failed.setdefault(name, []):
            self.failed[name].append(why)

    def skip(self, name: str, why: str) -> None:
        """``name`` could not be checked: ``why``, and how to check it."""
        if name not in self.failed:
            self.checked.pop(name, None)
            self.records.pop(name, None)
            self.unchecked.setdefault(name, why)

    def record(self, name: str, what: str) -> None:
        """``name`` is a record (``what`` it records), shown as it is."""
        if name not in self.failed and name not in self.unchecked:
            self.checked.pop(name, None)
            self.records.setdefault(name, what)

    def close(self) -> None:
        """Every file no check covered is not verified."""
        for name in sorted(self.files):
            if name not in self.checked and name not in self.failed and name not in self.unchecked \
                    and name not in self.records:
                self.unchecked[name] = "no check of the verifier covers this file"

    def lines(self, limit: int = 200, names: int = 3) -> list[str]:
        """The failures (one line each, at most ``limit``), then the files not verified and the
        records, grouped by reason (``names`` of each group quoted)."""
        out = []
        fails = [(name, why) for name, whys in sorted(self.failed.items()) for why in whys]
        for name, why in fails[:limit]:
            out.append(f"    FAIL {shown(name, 120)}: {shown(why, 300)}")
        if len(fails) > limit:
            out.append(f"    ... and {len(fails) - limit} more failures")
        for title, items in (("NOT VERIFIED", self.unchecked), ("record", self.records)):
            groups: dict[str, list[str]] = {}
            for name, why in sorted(items.items()):
                groups.setdefault(why, []).append(name)
            for why, group in sorted(groups.items(), key=lambda kv: kv[1][0]):
                shown_names = ", ".join(shown(n, 100) for n in group[:names])
                more = f" and {len(group) - names} more" if len(group) > names else ""
                out.append(f"    {title} {shown_names}{more}: {shown(why, 240)}")
        return out
