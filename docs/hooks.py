"""MkDocs hooks for the docs site: Sphinx roles in the docstrings read as code, and the
notebooks' links to the Markdown pages work on the site.

The docstrings write ``:func:`load``` and ``:class:`~rltops.model.Domain``` (what Sphinx and
IDEs read); mkdocstrings renders them as Markdown, where the role would show as text.  After a
page is rendered, each role before inline code is dropped, and a ``~`` target keeps only its
last name, as Sphinx shows it.

mkdocs-jupyter renders a notebook straight to HTML, so MkDocs neither rewrites nor checks its
links: ``[graph1.md](../graph1.md)`` (right in Jupyter, beside the ``.md`` files) would point
nowhere on the site.  Each ``href`` to a ``.md`` file in a notebook's page becomes the page's
URL, and one to a file the site lacks is a warning (an error under ``--strict``).
"""

from __future__ import annotations

import logging
import posixpath
import re
from typing import Any

from mkdocs.structure.files import Files
from mkdocs.structure.pages import Page

ROLE = re.compile(r":(?:py:)?(?:func|class|meth|mod|attr|data|exc|obj|const):(<code>)(~?)([^<]*)")
MARKDOWN_HREF = re.compile(r'href="([^":#]+\.md)(#[^"]*)?"')
log = logging.getLogger("mkdocs.hooks.rltops")


def _code(match: re.Match[str]) -> str:
    """The code of one role: the whole target, or only its last name after a ``~``."""
    target = match.group(3)
    return match.group(1) + (target.rsplit(".", 1)[-1] if match.group(2) else target)


def _notebook_links(html: str, page: Page, files: Files) -> str:
    """A notebook page's links to Markdown files, as links to their pages."""

    def site_link(match: re.Match[str]) -> str:
        source = posixpath.normpath(
            posixpath.join(posixpath.dirname(page.file.src_uri), match.group(1))
        )
        target = files.get_file_from_path(source)
        if target is None:
            log.warning(
                "notebook '%s' links to '%s', which is not in the docs", page.file.src_uri, source
            )
            return match.group(0)
        return f'href="{target.url_relative_to(page.file)}{match.group(2) or ""}"'

    return MARKDOWN_HREF.sub(site_link, html)


def on_page_content(html: str, *, page: Page, files: Files, **_: Any) -> str:
    """Every page's HTML with the roles before inline code removed; a notebook's links mended."""
    if page.file.src_uri.endswith((".py", ".ipynb")):
        html = _notebook_links(html, page, files)
    return ROLE.sub(_code, html)
