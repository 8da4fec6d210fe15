"""MkDocs hooks: the pages of the site that are files of the repository's top level.

``docs/architecture.md`` and ``docs/changelog.md`` stand for ``ARCHITECTURE.md`` and
``CHANGELOG.md`` (one text, read where it is): their content is read from there at build time
and their links to ``docs/...`` become links between pages of the site.
"""

from __future__ import annotations

import re
from pathlib import Path

TOP_LEVEL = {"architecture.md": "ARCHITECTURE.md", "changelog.md": "CHANGELOG.md"}
_DOCS_LINK = re.compile(r"\]\(docs/")


def on_page_markdown(markdown: str, page, config, files) -> str:
    name = TOP_LEVEL.get(page.file.src_uri)
    if name is None:
        return markdown
    text = (Path(config["docs_dir"]).parent / name).read_text(encoding="utf-8")
    text = _DOCS_LINK.sub("](", text)
    for top, page_name in (*((v, k) for k, v in TOP_LEVEL.items()), ("README.md", "index.md")):
        text = text.replace(f"]({top})", f"]({page_name})")
    return text
