"""A griffe extension for the API reference: docstrings written for ``help()`` and doctest,
rendered as the site's Markdown.

* Sphinx roles (:class:`~ssa_marl.envs.view.CatalogueView`, :func:`f`, :mod:`m`, :data:`D`,
  :meth:`m`, :attr:`a`) become cross-references of the site (optional ones: a target the site
  does not render, such as a private helper, stays code without a warning).
* Doctest lines are fenced as console code (griffe reads ``Example:`` as an admonition, whose
  text is Markdown), so that ``x["key"]`` is not read as a Markdown link.
* reStructuredText's simple tables (rows between ``=== ===`` rules) become Markdown tables, and
  its definition lists (a term, then its text indented by four spaces) a bold term and its
  paragraph, so that ``help()`` and the site read alike.
"""

from __future__ import annotations

import re

import griffe

ROLE = re.compile(r":(?:class|func|mod|data|meth|attr|obj|exc):`(~?)([^`<>]+?)`")


def _reference(match: re.Match) -> str:
    short, target = match.group(1), match.group(2).strip()
    title = target.rsplit(".", 1)[-1] if short else target
    if "." not in target:  # a bare name: no target to resolve
        return f"`{title}`"
    return f'<autoref identifier="{target}" optional><code>{title}</code></autoref>'


def _fence_doctests(text: str) -> str:
    lines, out, i = text.splitlines(), [], 0
    while i < len(lines):
        line = lines[i]
        if line.lstrip().startswith(">>>"):
            indent = len(line) - len(line.lstrip())
            block = []
            while i < len(lines) and lines[i].strip():
                block.append(lines[i][indent:])
                i += 1
            out += [" " * indent + "```pycon", *(" " * indent + b for b in block),
                    " " * indent + "```"]  # fmt: skip
            continue
        out.append(line)
        i += 1
    return "\n".join(out)


def _simple_tables(lines: list[str]) -> list[str]:
    out, i = [], 0
    while i < len(lines):
        rule = lines[i]
        if re.fullmatch(r"=+( +=+)+", rule.strip()):
            columns = [m.span() for m in re.finditer(r"=+", rule)]
            end = next((j for j in range(i + 1, len(lines)) if lines[j].strip() == rule.strip()),
                       None)  # fmt: skip
            if end is not None:
                rows = [
                    [line[a:b if k + 1 < len(columns) else None].strip() for k, (a, b) in
                     enumerate(columns)]
                    for line in lines[i + 1 : end] if line.strip()
                ]  # fmt: skip
                out += ["| " + " | ".join(r) + " |" for r in rows[:1]]
                out += ["| " + " | ".join("---" for _ in columns) + " |"]
                out += ["| " + " | ".join(r) + " |" for r in rows[1:]]
                i = end + 1
                continue
        out.append(rule)
        i += 1
    return out


def _definition_lists(lines: list[str]) -> list[str]:
    out, i = [], 0
    while i < len(lines):
        line = lines[i]
        following = lines[i + 1] if i + 1 < len(lines) else ""
        is_term = (
            line.strip()
            and not line.startswith(" ")
            and not line.rstrip().endswith(":")
            and (i == 0 or not lines[i - 1].strip())
            and following.startswith("    ")
            and not following.lstrip().startswith(">>>")
        )
        if not is_term:
            out.append(line)
            i += 1
            continue
        out += [f"**{line.strip()}**", ""]
        i += 1
        while i < len(lines) and (lines[i].startswith("    ") or not lines[i].strip()):
            if not lines[i].strip() and not (
                i + 1 < len(lines) and lines[i + 1].startswith("    ")
            ):
                break  # a blank line that ends the definition
            out.append(lines[i][4:])
            i += 1
    return out


class SphinxRoles(griffe.Extension):
    """Rewrites every docstring griffe loads (module docstring)."""

    def on_instance(self, *, node, obj, agent, **kwargs) -> None:
        if obj.docstring is not None:
            text = ROLE.sub(_reference, obj.docstring.value)
            lines = _definition_lists(_simple_tables(text.splitlines()))
            obj.docstring.value = _fence_doctests("\n".join(lines))
