"""Work-buffer layout of the generated evaluator: which v[] and d[] word holds each node's value.

The evaluator's RAM is two word arrays. Instead of one v word and one d word per node, words are
slots assigned by liveness at table generation (docs/tables.md, "Work buffer"):

* v[]: the leaves keep their rows (parameters 0 .. P-1, indicators P .. L-1: written by init and
  observe, read by every pass). An inner node whose value is read after the upward pass (a child of a
  scheduled MUL node: the downward pass forms the products of its siblings) or is the root gets a
  *persistent* slot of its own. Every other inner value is an upward *temporary*: it lives from its
  node's position in the upward order to its last reader's, and its slot is reused afterwards. The
  upward order comes in groups of one kernel; a group of temporaries takes a block of consecutive
  free slots, so each group stores into consecutive words.
* d[]: only nodes that need a derivative get a slot. A d value lives from its first incoming term to
  the step that processes its node (which reads it before writing its own children's terms, so a
  child's first term may reuse the slot); a served indicator's lives to the end (the posteriors read
  it). Slot 0 is never written: it reads as ZERO for the indicators that get no slot (unserved, or
  unreachable from the root). The first term into a slot *stores* (add(ZERO, t) = t bit for bit), so
  no slot is ever cleared.

Free slots are handed out smallest first, so the layout is a pure function of the schedule
(tests/tables/test_work_buffer.py replays the generated schedules on slot numbers: every read finds the
value it expects, so no live value is ever overwritten).
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass

ZERO_SLOT = 0                        # d[0]: never written, reads as ZERO


class _Slots:
    """Slot numbers from ``first`` up; a freed slot is reused (smallest first) before a new one is opened."""

    def __init__(self, first: int):
        self.top = first
        self.free: list[int] = []

    def take(self) -> int:
        if self.free:
            return heapq.heappop(self.free)
        self.top += 1
        return self.top - 1

    def give(self, slot: int) -> None:
        heapq.heappush(self.free, slot)


@dataclass(frozen=True)
class VLayout:
    slot: tuple[int, ...]            # v slot of every node
    n_slots: int                     # words of v[]
    n_persistent: int                # inner nodes with a slot of their own
    n_temporary: int                 # slots shared by the upward temporaries


def v_layout(n_leaves: int, kids: list, groups: list[list[int]], persistent: set[int],
             pinned: tuple[int, ...] = ()) -> VLayout:
    """Slots for the upward pass over ``groups`` (the upward order cut into groups that are each all
    persistent or all temporary; children come first): leaves keep their row, the ``pinned`` inner nodes
    (written by observe, not by the pass: the lookups) get L, L+1, ... in order, the ``persistent`` inner
    nodes the next ones in upward order, and each temporary group the lowest block of consecutive slots
    (above those) free when it starts. So every group stores into consecutive slots: the upward kernels
    need a first slot per run, not an output index per node. A value is free once its last reader is done."""
    order = [i for g in groups for i in g]
    last: dict[int, int] = {}
    for k, i in enumerate(order):
        for c in kids[i]:
            last[c] = k
    inner_persistent = list(pinned) + [i for i in order if i in persistent]
    persistent = set(inner_persistent)
    slot = list(range(n_leaves)) + [-1] * (len(kids) - n_leaves)
    for k, i in enumerate(inner_persistent):
        slot[i] = n_leaves + k
    base = n_leaves + len(inner_persistent)
    free: set[int] = set()
    top = base
    k = 0
    for group in groups:
        if group[0] not in persistent:
            start = x = base
            while x < start + len(group):            # the lowest run of len(group) free slots
                if x in free or x >= top:
                    x += 1
                else:
                    start = x = x + 1
            for j, i in enumerate(group):
                slot[i] = start + j
                free.discard(start + j)
            top = max(top, start + len(group))
        for i in group:
            for c in set(kids[i]):                   # values whose last reader is i
                if c >= n_leaves and c not in persistent and last[c] == k:
                    free.add(slot[c])
            if i not in persistent and i not in last:    # nobody reads it
                free.add(slot[i])
            k += 1
    return VLayout(tuple(slot), top, len(inner_persistent), top - base)


@dataclass(frozen=True)
class DLayout:
    slot: tuple[int, ...]            # d slot of every node that has one, ZERO_SLOT elsewhere
    first: tuple[tuple[bool, ...], ...]   # per scheduled node, per needed child: is this its first term
    n_slots: int                     # words of d[] (slot 0 included)


def d_layout(n: int, root: int, down: list[int], terms: list[list[int]], keep: set[int]) -> DLayout:
    """Slots for the downward pass over ``down`` (root first); ``terms[k]`` lists the children of
    ``down[k]`` that receive a term, in order; ``keep``: nodes whose d is read after the pass."""
    slots = _Slots(ZERO_SLOT + 1)
    slot = [ZERO_SLOT] * n
    slot[root] = slots.take()
    seen = {root}
    first = []
    for k, i in enumerate(down):
        if i not in keep:
            slots.give(slot[i])                      # d[i] is read before its children's terms
        marks = []
        for c in terms[k]:
            marks.append(c not in seen)
            if c not in seen:
                seen.add(c)
                slot[c] = slots.take()
        first.append(tuple(marks))
    return DLayout(tuple(slot), tuple(first), slots.top)


__all__ = ["DLayout", "VLayout", "ZERO_SLOT", "d_layout", "v_layout"]
