#!/usr/bin/env python3
"""Puts the paired changes of `rootdem compare A B --headline` into one column of the comparison
table of results/README.md ("Comparison with the paper"), row by row.

Usage: scripts/table_column.py COMPARE.txt TABLE.md "COLUMN HEADER" [--header "NEW HEADER"]

COMPARE.txt is the text `rootdem compare A B --headline` prints (its "headline number" section:
B − A with the 95 % paired seed bootstrap). Each table row (quantity, β, curve) is matched to
its headline line; the cell becomes "B − A [lo, hi]" in the table's number format
(paper_comparison.fmt), with "(n draws undefined)" kept. Rows with no line are left as they
are and listed on stderr. The file is rewritten in place; with --header the column's header
cell is renamed too.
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


def main(argv):
    if len(argv) not in (4, 6):
        sys.exit(__doc__)
    cells = headline(argv[1])
    path, column = argv[2], argv[3]
    rename = argv[5] if len(argv) == 6 and argv[4] == "--header" else None
    lines = open(path, encoding="utf-8").read().split("\n")
    col = None
    for i, line in enumerate(lines):
        parts = line.split("|")
        if col is None:
            names = [p.strip() for p in parts]
            if column in names:
                col = names.index(column)
                if rename:
                    parts[col] = f" {rename} "
                    lines[i] = "|".join(parts)
            continue
        if not line.startswith("|"):
            break
        if set(line) <= set("|-"):
            continue
        k = key(*(p.strip().replace("\\*", "*") for p in parts[1:4]))
        if k in cells:
            parts[col] = f" {cells[k]} "
            lines[i] = "|".join(parts)
        else:
            print(f"left as it was: {parts[1].strip()} | {parts[2].strip()} | {parts[3].strip()}", file=sys.stderr)
    if col is None:
        sys.exit(f"table_column.py: no column {column!r} in {path}")
    open(path, "w", encoding="utf-8").write("\n".join(lines))


if __name__ == "__main__":
    main(sys.argv)
