"""Prove a release target's z3 lemmas in a background thread while the verify run does other work.

The lemmas depend only on the target (kind, word, fractional bits) and the solver budget, and z3 runs in C
with the GIL released, so ``verify --tables`` starts them as soon as it has read the target the certificate
records (``TablesCheck.prefetch``) and the rebuild's bounds check finds them proved in
``z3_lemmas.lemmas_for``'s per-process cache; :func:`wait` joins the thread first, so nothing is proved twice
and no thread outlives the check. Nothing is skipped: the bounds check still asks for every lemma and reports
its status; a failure here is ignored (the bounds check proves again and reports it). docs/verify.md.
"""
from __future__ import annotations

import threading

_threads: dict[tuple, threading.Thread] = {}


def start(target) -> None:
    """Prove ``target``'s lemmas (the default budget, as the rebuild's bounds check asks) in a thread."""
    key = (target.kind, target.word_bits, getattr(target, "frac_bits", 0))
    if key in _threads:
        return

    def work() -> None:
        from iswhm_dsl.verify.analysis import z3_lemmas

        try:
            z3_lemmas.lemmas_for(target)
        except Exception:         # noqa: BLE001 - the bounds check proves again and reports
            pass
    t = threading.Thread(target=work, name="iswhm-z3-prefetch")
    _threads[key] = t
    t.start()


def wait(name: str | None = None) -> None:
    """Join every prefetch thread (``name``: a pipeline progress hook, waiting only before ``bounds``)."""
    if name is not None and name != "bounds":
        return
    for key, t in list(_threads.items()):
        t.join()
        _threads.pop(key, None)


__all__ = ["start", "wait"]
