#!/usr/bin/env python3
"""Plots a benchmark table of docs/benchmarks.md as SVG (no dependencies).

    tests/bench/plot_tables.py [docs/benchmarks.md] [docs/benchmarks_solved.svg]

Reads the table under "### Summary: solved by some search" (bench_pddl's
contingent run: per domain, instances and those solved by dfs / bfs / best /
world) and draws, per domain, one bar per search against the instances
(grey), as docs/benchmarks_solved.svg. Rerun it after updating the table.
"""

import html
import re
import sys

SEARCHES = [("dfs", "#3b6fd6"), ("bfs", "#7a3bd6"), ("best", "#e0a040"), ("world", "#2d7a2d")]


def summary_rows(text):
    """The rows of the summary table: (set, domain, instances, [dfs, bfs, best, world])."""
    start = text.index("### Summary: solved by some search")
    rows = []
    for line in text[start:].splitlines():
        if line.startswith("| all "):
            break
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 6 or not cells[2].isdigit():
            continue
        solved = [int(n) for n in re.findall(r"\d+", cells[5])]
        if len(solved) != 4:
            raise ValueError(f"row {line!r}: expected four counts in its last column")
        rows.append((cells[0], cells[1], int(cells[2]), solved))
    if not rows:
        raise ValueError("no rows found in the summary table")
    return rows


def svg(rows):
    bar, gap, label_w = 4, 6, 150  # px per bar, between domains, for the labels
    widest = max(r[2] for r in rows)
    scale = min(24, 600 / widest)  # px per instance
    row_h = bar * len(SEARCHES) + gap
    width = label_w + widest * scale + 60
    height = 40 + row_h * len(rows) + 30
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
           'font-family="sans-serif" font-size="11">',
           '<rect width="100%" height="100%" fill="white"/>',
           f'<text x="{label_w}" y="16" font-size="13">Contingent benchmarks: instances solved per search '
           '(bench_pddl, docs/benchmarks.md)</text>']
    x = label_w + 4
    for i, (name, colour) in enumerate(SEARCHES):
        out.append(f'<rect x="{x + i * 70}" y="24" width="10" height="8" fill="{colour}"/>'
                   f'<text x="{x + i * 70 + 14}" y="32">{name}</text>')
    out.append(f'<rect x="{x + 4 * 70}" y="24" width="10" height="8" fill="#d8dbe0"/>'
               f'<text x="{x + 4 * 70 + 14}" y="32">instances</text>')
    y = 40
    for suite, domain, instances, solved in rows:
        out.append(f'<text x="{label_w - 6}" y="{y + row_h / 2 + 2}" text-anchor="end">'
                   f'{html.escape(suite)} {html.escape(domain)}</text>')
        out.append(f'<rect x="{label_w}" y="{y}" width="{instances * scale}" height="{bar * len(SEARCHES)}" '
                   'fill="#eef0f3"/>')
        for k, (name, colour) in enumerate(SEARCHES):
            out.append(f'<rect x="{label_w}" y="{y + k * bar}" width="{solved[k] * scale}" height="{bar}" '
                       f'fill="{colour}"><title>{html.escape(domain)} {name}: {solved[k]} of {instances}</title></rect>')
        out.append(f'<text x="{label_w + instances * scale + 4}" y="{y + row_h / 2 + 2}" fill="#777">'
                   f'{max(solved)}/{instances}</text>')
        y += row_h
    out.append('</svg>')
    return "\n".join(out) + "\n"


def main():
    source = sys.argv[1] if len(sys.argv) > 1 else "docs/benchmarks.md"
    target = sys.argv[2] if len(sys.argv) > 2 else "docs/benchmarks_solved.svg"
    with open(source, encoding="utf-8") as f:
        rows = summary_rows(f.read())
    with open(target, "w", encoding="utf-8") as f:
        f.write(svg(rows))
    print(f"{target}: {len(rows)} domains")


if __name__ == "__main__":
    main()
