"""``skyrisk data list`` and ``skyrisk data path``: the real data sets of :mod:`skyrisk.datasets`."""

from __future__ import annotations

import json

from skyrisk.datasets import DATA_DIR_ENV, data_dir, data_file, data_table
from skyrisk.validate import printable

__all__ = ["add_data_parser"]


def add_data_parser(subparsers) -> None:
    """Add ``skyrisk data list`` and ``skyrisk data path`` to ``subparsers``."""
    p = subparsers.add_parser("data", help="the public data sets skyrisk reads but does not ship: list them, find them",
                              description=f"Data files are read from ${DATA_DIR_ENV} when it is set (a folder that "
                                          "already holds them), else from a checkout's ../shared/data, else from "
                                          "skyrisk's cache folder, where they are downloaded on first use and "
                                          "checked against their SHA-256.")
    sub = p.add_subparsers(dest="data_command", required=True, parser_class=type(p))
    s = sub.add_parser("list", help="each data set: whether it is here and where, its licence and its source")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(run=_cmd_list)
    s = sub.add_parser("path", help="the data folder, or with NAME that data set's file (downloaded if needed)")
    s.add_argument("name", nargs="?", metavar="NAME", help="a data set's file name (see skyrisk data list)")
    s.set_defaults(run=_cmd_path)


def _cmd_list(args) -> int:
    rows = data_table()
    if args.json:
        print(json.dumps({"data_dir": str(data_dir()), "data_sets": rows}))
        return 0
    print(f"data folder: {printable(str(data_dir()))}")
    for r in rows:
        state = "present" if r["present"] else "absent "
        print(f"{state}  {r['name']:<38} {printable(r['licence'])}")
        print(f"         {printable(r['title'])}")
        print(f"         source: {printable(r['source'])}")
        print(f"         from {r['url']}")
        print(f"         {'at' if r['present'] else 'problem'}: {printable(r['path'] if r['present'] else r['problem'])}")
    return 0


def _cmd_path(args) -> int:
    print(printable(str(data_dir() if args.name is None else data_file(args.name))))
    return 0
