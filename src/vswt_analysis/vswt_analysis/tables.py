"""Plain-text and Markdown tables of the comparisons."""

from __future__ import annotations


def text_table(head, rows) -> str:
    """Return ``rows`` under ``head`` as fixed-width text columns."""
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h)
              for i, h in enumerate(head)]
    out = ['  '.join(h.ljust(w) for h, w in zip(head, widths, strict=False))]
    out += ['  '.join(c.ljust(w) for c, w in zip(r, widths, strict=False)) for r in rows]
    return '\n'.join(out)


def md_table(head, rows) -> str:
    """Return ``rows`` under ``head`` as a Markdown table."""
    out = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    out += ['| ' + ' | '.join(r) + ' |' for r in rows]
    return '\n'.join(out)
