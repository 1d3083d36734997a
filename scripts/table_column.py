#!/usr/bin/env python3
"""Puts the paired changes of `rootdem compare A B --headline` into one column of the comparison
table of results/README.md ("Comparison with the paper"), row by row.

Usage: scripts/table_column.py COMPARE.txt TABLE.md "COLUMN HEADER" [--header "NEW HEADER"]
       scripts/table_column.py --values COMPARISON.md TABLE.md

COMPARE.txt is the text `rootdem compare A B --headline` prints (its "headline number" section:
B − A with the 95 % paired seed bootstrap). Each table row (quantity, β, curve) is matched to
its headline line; the cell becomes "B − A [lo, hi]" in the table's number format
(paper_comparison.fmt), with "(n draws undefined)" kept. Rows with no line are left as they
are and listed on stderr. The file is rewritten in place; with --header the column's header
cell is renamed too.

With --values, COMPARISON.md is the table `scripts/paper_comparison.py DIR` prints for the
ensemble the table reports: its "this work" and "fit t-interval" cells replace those of the
table's columns whose headers begin with those words, row by row (quantity, β, curve).
"""
import re
import sys

from paper_comparison import fmt

LINE = re.compile(
    r"^(?P<name>.+?)\s+(?P<a>\S+)\s+(?P<b>\S+)\s+(?P<d>\S+) \[\s*(?P<lo>\S+),\s*(?P<hi>\S+)\](?P<extra>.*)$"
)


def headline(path):
    """{name: cell} of the compare text's headline section."""
    out, on = {}, False
    for line in open(path, encoding="utf-8"):
        line = line.rstrip("\n")
        if line.startswith("headline number"):
            on = True
            continue
        m = LINE.match(line) if on else None
        if m:
            num = [float(m[k]) for k in ("d", "lo", "hi")]
            cell = f"{fmt(num[0], '+')} [{fmt(num[1], '+')}, {fmt(num[2], '+')}]"
            out[m["name"].strip()] = cell + m["extra"].rstrip()
    return out


def key(quantity, beta, curve):
    """The compare text's name for a table row."""
    b = f"β = {beta}"
    if quantity == "γ":
        return f"γ ({b}, {curve})"
    if quantity.startswith("γ for K_b ≤ H⟨d⟩"):
        return f"γ for K_b ≤ H⟨d⟩ ({b}, {curve})"
    if quantity.startswith("γ(β=1.54) − γ(β=0.86), collapsed, below"):
        return "γ(β = 1.54) − γ(β = 0.86), collapsed"
    if quantity.startswith("γ(β=1.54) − γ(β=0.86), collapsed, K_b ≤"):
        return "γ(β = 1.54) − γ(β = 0.86) for K_b ≤ H⟨d⟩, collapsed"
    if quantity.startswith("K_b*/(H⟨d⟩)"):
        return f"K_b*/(H⟨d⟩) ({b}, {curve})"
    if quantity.startswith("straight above"):
        return f"straight above K_b/(H⟨d⟩) ({b}, {curve})"
    if quantity.startswith("S(Φ"):
        return f"S(Φ max) − S(Φ min), mean over K_b ({b})"
    if quantity.startswith("collapse ratio"):
        return f"collapse ratio ({b})"
    return None


def row_key(parts):
    """(quantity, β, curve) of a markdown table row split at "|"."""
    return tuple(p.strip().replace("\\*", "*") for p in parts[1:4])


def is_body(line):
    return line.startswith("|") and not set(line) <= set("|-")


def values(path):
    """{(quantity, β, curve): {header: cell}} of a paper_comparison.py table."""
    out, names = {}, None
    for line in open(path, encoding="utf-8"):
        parts = line.rstrip("\n").split("|")
        if names is None:
            if line.startswith("| quantity"):
                names = [p.strip() for p in parts]
            continue
        if not is_body(line):
            continue
        out[row_key(parts)] = {n: parts[i].strip() for i, n in enumerate(names) if n}
    return out


def fill(path, cell_of, columns, rename=None):
    """Rewrites the first table of `path` whose header has every column of `columns` (header
    prefixes): cell_of(row key, column) gives the new cell, or None to leave it."""
    lines = open(path, encoding="utf-8").read().split("\n")
    cols = None
    for i, line in enumerate(lines):
        parts = line.split("|")
        if cols is None:
            names = [p.strip() for p in parts]
            found = [next((j for j, n in enumerate(names) if n.startswith(c)), None) for c in columns]
            if line.startswith("|") and None not in found:
                cols = found
                if rename:
                    parts[cols[0]] = f" {rename} "
                    lines[i] = "|".join(parts)
            continue
        if not line.startswith("|"):
            break
        if not is_body(line):
            continue
        for c, j in zip(columns, cols):
            cell = cell_of(row_key(parts), c)
            if cell is None:
                print(f"left as it was: {' | '.join(row_key(parts))} ({c})", file=sys.stderr)
            else:
                parts[j] = f" {cell} "
        lines[i] = "|".join(parts)
    if cols is None:
        sys.exit(f"table_column.py: no table with columns {columns!r} in {path}")
    open(path, "w", encoding="utf-8").write("\n".join(lines))


def main(argv):
    if len(argv) == 4 and argv[1] == "--values":
        v = values(argv[2])
        columns = ["this work", "fit t-interval"]
        fill(argv[3], lambda k, c: v.get(k, {}).get(c), columns)
        return
    if len(argv) not in (4, 6):
        sys.exit(__doc__)
    cells = headline(argv[1])
    rename = argv[5] if len(argv) == 6 and argv[4] == "--header" else None
    fill(argv[2], lambda k, c: cells.get(key(*k)), [argv[3]], rename)


if __name__ == "__main__":
    main(sys.argv)
