"""A Griffe extension for the site: the docstrings' Sphinx roles (:class:`~xytable.sim.run.RunResult`,
:func:`run`) become code spans, as Markdown renders them, instead of showing as raw text."""

import re

import griffe

ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|data|attr|exc|obj|const):`([^`]+)`")


def _span(m: re.Match) -> str:
    text = m.group(1)
    if "<" in text:  # `title <target>`: the title
        return f"`{text.split('<')[0].strip()}`"
    short = text.startswith("~")
    text = text.lstrip("~.")
    return f"`{text.rsplit('.', 1)[-1] if short else text}`"


class SphinxRolesAsCode(griffe.Extension):
    def on_instance(self, *, obj: griffe.Object, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = ROLE.sub(_span, obj.docstring.value)
