"""``docs/parameters.md`` made from :class:`DetectorParams` itself: every field, grouped by stage, with its type,
default and the comment beside it in the source, so that the page cannot drift from the code.

``python -m crossdet.detector.params_doc > docs/parameters.md`` writes it; a test checks that the file matches.
"""

from __future__ import annotations

import inspect
import re
from dataclasses import MISSING, fields

from .params import DetectorParams

__all__ = ["markdown"]

_GROUP = re.compile(r"^\s*# --- (.+?) -+\s*$")
_FIELD = re.compile(r"^    (\w+): ([^=]+?) = (.+?)(?:\s+#: (.*))?$")
_MORE = re.compile(r"^\s+#: ?(.*)$")


def _default(f) -> str:
    if f.default is not MISSING:
        v = f.default
    elif f.default_factory is not MISSING:  # pragma: no cover - no field has a factory today
        v = f.default_factory()
    else:  # pragma: no cover
        return ""
    if isinstance(v, frozenset):
        from .params import RESCUES, SEARCH_STAGES

        order = SEARCH_STAGES + RESCUES
        return ", ".join(sorted(v, key=order.index))
    if type(v).__name__ == "PatternSpec":
        return "MBZIRC's (`fisheye.MBZIRC`)"
    return repr(v)


def markdown() -> str:
    """The parameters page (Markdown): one table per stage group, in the order of the source."""
    src = inspect.getsource(DetectorParams).splitlines()
    known = {f.name: f for f in fields(DetectorParams)}
    groups: list[tuple[str, list[list[str]]]] = []
    last: list[str] | None = None
    for line in src:
        g = _GROUP.match(line)
        if g:
            groups.append((g.group(1), []))
            last = None
            continue
        m = _FIELD.match(line)
        if m and m.group(1) in known and groups:
            last = [m.group(1), m.group(2).strip(), _default(known[m.group(1)]), (m.group(4) or "").strip()]
            groups[-1][1].append(last)
            continue
        more = _MORE.match(line)
        if more and last is not None:
            last[3] = (last[3] + " " + more.group(1).strip()).strip()
            continue
        if line.strip() and not line.strip().startswith("#"):
            last = None
    out = ["# Detector parameters", "",
           "Every field of `crossdet.DetectorParams` (frozen; `dataclasses.replace` or `DetectorParams(**changes)` "
           "make variants, `without(...)` turns stages and rescues off), grouped by stage in the order a frame "
           "runs them. Generated from the source by `python -m crossdet.detector.params_doc`; "
           "`tests/detector/test_params_doc.py` checks that this page matches it.", ""]
    for title, rows in groups:
        if not rows:
            continue
        out += [f"## {title[0].upper() + title[1:]}", "", "| field | type | default | meaning |", "|---|---|---|---|"]
        for name, typ, default, doc in rows:
            doc = doc.replace("|", "\\|")
            out.append(f"| `{name}` | `{typ}` | `{default}` | {doc} |")
        out.append("")
    missing = sorted(set(known) - {r[0] for _, rows in groups for r in rows})
    if missing:
        raise RuntimeError(f"DetectorParams fields outside a '# --- group ---' heading: {missing}")
    return "\n".join(out)


if __name__ == "__main__":  # pragma: no cover
    print(markdown())
