"""Griffe extension of the docs build (mkdocs.yml): the docstrings are written in reST roles
(``:func:`x```, ``:class:`X```, double backquotes, ``text::`` before a literal block) and mkdocstrings
renders Markdown; this turns those into Markdown code spans and code blocks."""

from __future__ import annotations

import re

import griffe

ROLE = re.compile(r":(?:func|class|mod|attr|data|meth|obj|exc):`~?([^`]+)`")
DOUBLE = re.compile(r"(?<!`)``([^`]+)``(?!`)")


def rst_to_markdown(text: str) -> str:
    text = ROLE.sub(r"`\1`", text)
    text = DOUBLE.sub(r"`\1`", text)
    return re.sub(r"(\S)\s*::$", r"\1:", text, flags=re.M)  # the indented block after it is a code block


class RstRoles(griffe.Extension):
    def on_object(self, *, obj, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = rst_to_markdown(obj.docstring.value)
