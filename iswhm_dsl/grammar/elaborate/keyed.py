"""Keyed tables: a ``cpt:`` or ``function:`` mapping of parent-state keys (``*`` wildcards and a
``default``) -> the value node that covers each parent configuration."""
from __future__ import annotations

import itertools

from iswhm_dsl.errors import Span, SpecError
from iswhm_dsl.grammar.document import DMap, DNode
from iswhm_dsl.grammar.elaborate.schema import MAX_MATCH_WORK
from iswhm_dsl.grammar.elaborate.values import did_you_mean


def keyed(node: DMap, name: str, pnames: list[str], pstates: list[tuple[str, ...]], what: str,
           at: Span) -> list[DNode]:
    """For each parent configuration (product order), the value node of the key that covers it.

    A key lists one state or ``*`` per parent, joined by commas; the most specific matching key
    (most non-``*`` positions) wins; ``default`` covers rows no key matches. ``at`` is where an
    uncovered row is reported (the ``cpt:`` / ``function:`` key).
    """
    keys: list[tuple[tuple[int | None, ...], int, str, Span, DNode]] = []
    default = None
    seen: dict[tuple, str] = {}
    for key, value in node.items.items():
        span = node.key_span(key)
        if key.strip() == "default":
            default = value
            continue
        parts = [s.strip() for s in key.split(",")]
        if len(parts) != len(pnames):
            have = f"parents ({', '.join(pnames)})" if pnames else "no parents (use 'default:' only)"
            raise SpecError.at("E159", f"key {key!r} of the {what} names {len(parts)} parent state(s); "
                               f"{name!r} has {len(pnames)} {have}", span,
                               "list one state or * per parent, in parent order, joined by ', '")
        pattern: list[int | None] = []
        for part, pname, pst in zip(parts, pnames, pstates):
            if part == "*":
                pattern.append(None)
            elif part in pst:
                pattern.append(pst.index(part))
            else:
                raise SpecError.at("E159", f"key {key!r} of the {what}: {part!r} is not a state of parent "
                                   f"{pname!r} (states: {', '.join(pst)})", span,
                                   did_you_mean(part, pst) or "use a state name or *")
        pat = tuple(pattern)
        if pat in seen:
            raise SpecError.at("E105", f"keys {seen[pat]!r} and {key!r} of the {what} are the same key", span)
        seen[pat] = key
        keys.append((pat, sum(p is not None for p in pat), key, span, value))
    nrows = 1
    for s in pstates:
        nrows *= len(s)
    # A key naming every parent's state is the most specific possible and unique, so it is looked
    # up directly; only keys with a '*' are scanned per row (keeps large keyed tables linear).
    exact = {k[0]: k for k in keys if k[1] == len(pnames)}
    wild = [k for k in keys if k[1] < len(pnames)]
    if nrows * max(len(wild), 1) > MAX_MATCH_WORK:
        raise SpecError.at("E204", f"the {what} has {nrows} rows and {len(wild)} keys with '*': too many to "
                           f"match (limit {MAX_MATCH_WORK} row-key pairs)", at, "write the rows as a list instead")
    chosen: list[DNode] = []
    for config in itertools.product(*(range(len(s)) for s in pstates)):
        hit = exact.get(config)
        if hit is not None:
            chosen.append(hit[4])
            continue
        best = None
        tie = None
        for k in wild:
            if all(p is None or p == c for p, c in zip(k[0], config)):
                if best is None or k[1] > best[1]:
                    best, tie = k, None
                elif k[1] == best[1]:
                    tie = k
        shown = ", ".join(pstates[i][c] for i, c in enumerate(config))
        if tie is not None:
            raise SpecError.at("E159", f"keys {best[2]!r} and {tie[2]!r} of the {what} both match the parent "
                               f"states ({shown}) equally specifically", tie[3],
                               f"add the key \"{shown}\" or make one key more specific")
        if best is None:
            if default is None:
                raise SpecError.at("E159", f"no key of the {what} covers the parent states ({shown})",
                                   at, f"add the key \"{shown}\" or a 'default:' row")
            chosen.append(default)
        else:
            chosen.append(best[4])
    return chosen
