"""The generated blocks of the docs: the committed one, and a fresh one spliced in.

A block runs from its begin marker to its end marker, both included. The reproduction
scripts (``reproduce_paper``, ``reproduce_identification``, ``reproduce_plants``,
``reproduce_sweeps``) read the committed block for ``--check`` and splice the fresh one
for ``--write-docs`` with these two functions.
"""

from __future__ import annotations


def current_block(doc: str, begin: str, end: str) -> str:
    """The block of ``doc`` between ``begin`` and ``end``, markers included ("" if none)."""
    _, found, rest = doc.partition(begin)
    return begin + rest.partition(end)[0] + end if found else ""


def splice(doc: str, block: str, begin: str, end: str, where: object = "the doc") -> str:
    """``doc`` with its block replaced by ``block``; appended where ``doc`` has none.

    A begin marker without its end marker is an error (``SystemExit``, naming ``where``,
    the file): nothing past it would survive the splice.
    """
    head, found, rest = doc.partition(begin)
    if not found:
        return doc.rstrip("\n") + "\n\n" + block + "\n"
    _, found, tail = rest.partition(end)
    if not found:
        raise SystemExit(f"{where}: {begin} without {end}")
    return head + block + tail
