"""Genomes: a declared layout of named segments, each gene in [0, 1] with a physical range.

The GA sees only genes in [0, 1] (the paper's real-coded GA). A `GenomeLayout` says which
slice of the gene vector means what, and maps it linearly to physical values and back.
"""

from __future__ import annotations

import dataclasses

import jax
import numpy as np


@dataclasses.dataclass(frozen=True)
class Segment:
    """`size` consecutive genes decoded as low + gene * (high - low)."""

    name: str
    size: int
    low: float
    high: float
    unit: str
    description: str


@dataclasses.dataclass(frozen=True)
class GenomeLayout:
    segments: tuple[Segment, ...]

    @property
    def size(self) -> int:
        """Number of genes G."""
        return sum(s.size for s in self.segments)

    def slices(self) -> dict[str, slice]:
        out, start = {}, 0
        for s in self.segments:
            out[s.name] = slice(start, start + s.size)
            start += s.size
        return out

    def decode(self, genes: jax.Array) -> dict[str, jax.Array]:
        """Physical values {segment: (..., size)} of genes (..., G)."""
        out = {}
        for s, sl in zip(self.segments, self.slices().values()):
            out[s.name] = s.low + genes[..., sl] * (s.high - s.low)
        return out

    def to_dict(self, genes) -> dict:
        """JSON-ready {segment: list of physical values} of one genome (G,)."""
        decoded = self.decode(np.asarray(genes, dtype=np.float64))
        return {k: np.asarray(v).tolist() for k, v in decoded.items()}

    def describe(self) -> str:
        """A Markdown table of the layout: genes, physical range, unit and meaning."""
        rows = ["| genes | segment | range | unit | meaning |", "|---|---|---|---|---|"]
        for s, sl in zip(self.segments, self.slices().values()):
            genes = f"{sl.start}" if s.size == 1 else f"{sl.start}-{sl.stop - 1}"
            rows.append(f"| {genes} | {s.name} | {s.low:g} .. {s.high:g} | {s.unit} | "
                        f"{s.description} |")
        rows.append(f"\n{self.size} genes in all.")
        return "\n".join(rows)

    def fingerprint(self) -> list:
        """A JSON-able summary that identifies the layout (for checkpoint compatibility)."""
        return [[s.name, s.size, s.low, s.high] for s in self.segments]
