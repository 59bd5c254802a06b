"""Every flag of every command says what it is, and every numeric flag its default (issue 15:
``--law``, ``--seed``, ``--modes``, ``--elements``, ``--draws``, ``--generations`` and
``--family`` had no help or default)."""

import argparse

from slewopt.cli.main import build_parser


def _commands():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices.items()


def _flags():
    for name, p in _commands():
        for action in p._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            yield name, action


def test_every_flag_has_help():
    missing = [f"{name} {'/'.join(a.option_strings) or a.dest}" for name, a in _flags()
               if not a.help or a.help == argparse.SUPPRESS]
    assert missing == []


def test_every_numeric_flag_names_its_default():
    missing = [f"{name} {'/'.join(a.option_strings)}" for name, a in _flags()
               if a.option_strings and a.type in (int, float) and "default" not in (a.help or "")]
    assert missing == []


def test_every_choice_flag_names_its_default_or_is_required():
    missing = [f"{name} {'/'.join(a.option_strings)}" for name, a in _flags()
               if a.option_strings and a.choices and not a.required
               and "default" not in (a.help or "")]
    assert missing == []


def test_umax_range_has_one_form():
    forms = {name: a.metavar for name, a in _flags() if "--umax-range" in a.option_strings}
    assert forms == {"surfaces": "LO,HI", "tune": "LO,HI"}
