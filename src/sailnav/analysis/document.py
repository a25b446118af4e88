"""A small document model rendered to Markdown or LaTeX (for the analysis report).

Text may contain inline math between single dollars (valid in both outputs); equations are
SymPy expressions or LaTeX strings; tables are lists of cells (strings, inline math
allowed).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import sympy as sp

__all__ = ["Document", "latex"]


def latex(expr: object, **options: object) -> str:
    """LaTeX of a SymPy object (strings pass through)."""
    if isinstance(expr, str):
        return expr
    return sp.latex(expr, **options)


@dataclass
class _Block:
    kind: str
    content: object
    extra: object = None


@dataclass
class Document:
    """A titled sequence of headings, paragraphs, equations and tables.

    Attributes
    ----------
    title
        Document title.
    blocks
        The content, in order.
    """

    title: str
    blocks: list[_Block] = field(default_factory=list)

    def heading(self, text: str, level: int = 2) -> Document:
        """Add a heading (level 2 = section)."""
        self.blocks.append(_Block("heading", text, level))
        return self

    def text(self, text: str) -> Document:
        """Add a paragraph."""
        self.blocks.append(_Block("text", text))
        return self

    def bullets(self, items: Sequence[str]) -> Document:
        """Add a bulleted list."""
        self.blocks.append(_Block("bullets", list(items)))
        return self

    def equation(self, expr: object, lhs: str | None = None) -> Document:
        """Add a displayed equation ``lhs = expr`` (``expr`` SymPy or LaTeX)."""
        body = latex(expr)
        self.blocks.append(_Block("math", body if lhs is None else f"{lhs} = {body}"))
        return self

    def table(self, header: Sequence[str], rows: Sequence[Sequence[object]]) -> Document:
        """Add a table."""
        self.blocks.append(_Block("table", [list(header), [[str(c) for c in r] for r in rows]]))
        return self

    # -------------------------------------------------------------------- output
    def to_markdown(self) -> str:
        """Render as Markdown (``$...$`` inline and ``$$...$$`` display math)."""
        out = [f"# {self.title}", ""]
        for b in self.blocks:
            if b.kind == "heading":
                out += ["#" * int(b.extra) + " " + str(b.content), ""]
            elif b.kind == "text":
                out += [str(b.content), ""]
            elif b.kind == "bullets":
                out += [f"- {item}" for item in b.content] + [""]
            elif b.kind == "math":
                out += ["$$", str(b.content), "$$", ""]
            elif b.kind == "table":
                header, rows = b.content
                out.append("| " + " | ".join(header) + " |")
                out.append("|" + "---|" * len(header))
                out += ["| " + " | ".join(r) + " |" for r in rows]
                out.append("")
        return "\n".join(out).rstrip() + "\n"

    def to_latex(self) -> str:
        """Render as a standalone LaTeX document (article class, amsmath)."""

        def esc(s: str) -> str:
            # Escape text outside inline math.
            parts = s.split("$")
            for i in range(0, len(parts), 2):
                p = parts[i]
                for a, b in (("\\", r"\textbackslash{}"), ("&", r"\&"), ("%", r"\%"),
                             ("#", r"\#"), ("_", r"\_"), ("{", r"\{"), ("}", r"\}"),
                             ("`", "")):
                    p = p.replace(a, b)
                parts[i] = p
            return "$".join(parts)

        out = [r"\documentclass[10pt]{article}", r"\usepackage{amsmath,amssymb}",
               r"\usepackage[margin=2cm]{geometry}", r"\allowdisplaybreaks",
               r"\setcounter{MaxMatrixCols}{20}",
               r"\title{" + esc(self.title) + "}", r"\date{}", r"\begin{document}",
               r"\maketitle"]
        sections = {2: "section", 3: "subsection", 4: "subsubsection"}
        for b in self.blocks:
            if b.kind == "heading":
                out.append("\\" + sections.get(int(b.extra), "paragraph") + "*{"
                           + esc(str(b.content)) + "}")
            elif b.kind == "text":
                out += [esc(str(b.content)), ""]
            elif b.kind == "bullets":
                out.append(r"\begin{itemize}")
                out += [r"\item " + esc(item) for item in b.content]
                out.append(r"\end{itemize}")
            elif b.kind == "math":
                out += [r"\begin{equation*}", str(b.content), r"\end{equation*}"]
            elif b.kind == "table":
                header, rows = b.content
                out.append(r"\begin{center}\begin{tabular}{" + "l" * len(header) + "}")
                out.append(" & ".join(esc(h) for h in header) + r" \\ \hline")
                out += [" & ".join(esc(c) for c in r) + r" \\" for r in rows]
                out.append(r"\end{tabular}\end{center}")
        out.append(r"\end{document}")
        return "\n".join(out) + "\n"
