"""``.. skyrisk-cli:: SUBCOMMAND [SUBSUBCOMMAND]``: a ``skyrisk`` sub-command's usage and options, read from
the parser the command itself uses (``skyrisk.cli._parser()``), so the page cannot drift from the command.
``.. skyrisk-cli-index::`` lists every sub-command with a link to its page (``cli/<name>``, a missing page
is an unresolved reference: a warning, so an error under ``-W``).
"""

from __future__ import annotations

import argparse
import os

from docutils import nodes
from sphinx import addnodes
from sphinx.util.docutils import SphinxDirective


def parser():
    os.environ.setdefault("COLUMNS", "100")  # argparse wraps usage to the terminal's width
    from skyrisk.cli import _parser

    return _parser()


def subparsers(p: argparse.ArgumentParser) -> dict[str, tuple[argparse.ArgumentParser, str]]:
    """Sub-command name → (its parser, its help)."""
    out = {}
    for action in p._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            out.update({name: (sp, helps.get(name) or "") for name, sp in action.choices.items()})
    return out


def commands(p=None, prefix=()):
    """Every sub-command path, e.g. ``("plan", "convert")``, with its parser and help."""
    p = parser() if p is None else p
    for name, (sp, help_) in subparsers(p).items():
        yield prefix + (name,), sp, help_
        yield from commands(sp, prefix + (name,))


def page_name(path) -> str:
    return "cli/" + "-".join(path)


def _option_terms(action) -> str:
    if not action.option_strings:
        return action.metavar or action.dest
    if action.nargs == 0:
        return ", ".join(action.option_strings)
    metavar = action.metavar or action.dest.upper()
    if isinstance(metavar, tuple):
        metavar = " ".join(metavar)
    elif isinstance(action.nargs, int) and action.nargs > 1:
        metavar = " ".join([metavar] * action.nargs)
    return ", ".join(f"{o} {metavar}" for o in action.option_strings)


class CliDirective(SphinxDirective):
    required_arguments = 1
    optional_arguments = 2

    def run(self):
        path = tuple(self.arguments)
        found = {c[0]: (c[1], c[2]) for c in commands()}
        if path not in found:
            raise self.error(f"skyrisk has no sub-command {' '.join(path)!r}; it has "
                             + ", ".join(" ".join(c) for c in found))
        sp, help_ = found[path]
        out = []
        if help_:
            out.append(nodes.paragraph(text=help_[0].upper() + help_[1:] + "."))
        if sp.description:
            out.append(nodes.paragraph(text=sp.description))
        out.append(nodes.rubric(text="Usage"))
        out.append(nodes.literal_block(text=sp.format_usage().removeprefix("usage: ").strip(), language="text"))
        children = [(p, h) for p, _, h in commands() if p[:-1] == path and len(p) == len(path) + 1]
        if children:
            out.append(nodes.rubric(text="Sub-commands"))
            out.append(_command_list(self, children))
        groups = [g for g in sp._action_groups if g._group_actions]
        for group in groups:
            actions = [a for a in group._group_actions
                       if a.help != argparse.SUPPRESS and not isinstance(a, argparse._SubParsersAction)]
            if not actions:
                continue
            out.append(nodes.rubric(text=(group.title or "options").capitalize()))
            dl = nodes.definition_list()
            for a in actions:
                item = nodes.definition_list_item()
                item += nodes.term("", "", nodes.literal(text=_option_terms(a)))
                text = a.help or ""
                if "%(" in text:
                    try:
                        text = text % {**vars(a), "prog": sp.prog}
                    except (KeyError, TypeError, ValueError):
                        pass
                if a.choices and not all(str(c) in text for c in a.choices):
                    text += (" " if text else "") + "(one of: " + ", ".join(map(str, a.choices)) + ")"
                if a.required and a.option_strings:
                    text += " (required)"
                item += nodes.definition("", nodes.paragraph(text=text))
                dl += item
            out.append(dl)
        if sp.epilog:
            out.append(nodes.paragraph(text=sp.epilog))
        return out


def _command_list(directive, paths):
    bl = nodes.bullet_list()
    for path, help_ in paths:
        ref = addnodes.pending_xref("", refdomain="std", reftype="doc", reftarget="/" + page_name(path),
                                    refexplicit=True, refwarn=True)
        ref += nodes.literal(text="skyrisk " + " ".join(path))
        para = nodes.paragraph()
        para += ref
        if help_:
            para += nodes.Text(": " + help_)
        bl += nodes.list_item("", para)
    return bl


class CliIndexDirective(SphinxDirective):
    def run(self):
        return [_command_list(self, [(p, h) for p, _, h in commands()])]


def setup(app):
    app.add_directive("skyrisk-cli", CliDirective)
    app.add_directive("skyrisk-cli-index", CliIndexDirective)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
