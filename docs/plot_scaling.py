"""Writes docs/scaling.svg: wall time against the number of horns of the Monte-Carlo with
the dense QR and with the structured solver (100 maps), and of the exact engine (5
sub-bands, extended matrix, one core).

The numbers are the README's "Larger arrays" table (measured; see the commands there).
Standard library only: python3 docs/plot_scaling.py
"""

import math
import pathlib

# horns: (dense s, structured s, exact s), 2026-12-23, one sitting; None where not run.
TIMES = {
    16: (0.304, 1.59, 0.289),
    36: (1.61, 9.29, 2.51),
    64: (6.92, 32.5, 14.8),
    144: (67.9, 183.2, 159.7),
}
# Runs of another day's host, drawn hollow: (horns, series index, s). The structured
# solver ran about 3x faster there (144 horns: 57.7 s against 183 s).
OTHER_HOST = [(400, 1, 517.6)]
W, H, L, R, T, B = 560, 380, 70, 20, 20, 55


def x_of(n):
    lo, hi = math.log10(10), math.log10(500)
    return L + (math.log10(n) - lo) / (hi - lo) * (W - L - R)


def y_of(t):
    lo, hi = math.log10(0.1), math.log10(1000)
    return H - B - (math.log10(t) - lo) / (hi - lo) * (H - T - B)


def series(index, colour, label, dash, right=False):
    """One series; its label above its last point, or to the right of it."""
    points = [(n, v[index]) for n, v in TIMES.items() if v[index] is not None]
    path = " ".join(f"{x_of(n):.1f},{y_of(t):.1f}" for n, t in points)
    dots = "".join(
        f'<circle cx="{x_of(n):.1f}" cy="{y_of(t):.1f}" r="3.5" fill="{colour}"/>'
        for n, t in points
    )
    hollow = "".join(
        f'<circle cx="{x_of(n):.1f}" cy="{y_of(t):.1f}" r="4" fill="white" '
        f'stroke="{colour}" stroke-width="2"/><text x="{x_of(n) - 8:.1f}" '
        f'y="{y_of(t) + 4:.1f}" fill="{colour}" font-size="11" text-anchor="end">'
        f'2026-12-15 host</text>'
        for n, i, t in OTHER_HOST
        if i == index
    )
    n, t = points[-1]
    x, y, anchor = (x_of(n) + 8, y_of(t) + 4, "start") if right else (
        x_of(n) - 6, y_of(t) - 9, "end")
    text = (f'<text x="{x:.1f}" y="{y:.1f}" fill="{colour}" '
            f'font-size="12" text-anchor="{anchor}">{label}</text>')
    return (f'<polyline points="{path}" fill="none" stroke="{colour}" stroke-width="2" '
            f'stroke-dasharray="{dash}"/>{dots}{hollow}{text}')


def main():
    grid = []
    for n in (16, 36, 64, 144, 400):
        grid.append(f'<line x1="{x_of(n):.1f}" y1="{T}" x2="{x_of(n):.1f}" y2="{H - B}" '
                    f'stroke="#ddd"/><text x="{x_of(n):.1f}" y="{H - B + 16}" '
                    f'font-size="11" text-anchor="middle">{n}</text>')
    for t, label in ((0.1, "0.1 s"), (1, "1 s"), (10, "10 s"), (100, "100 s"), (600, "10 min")):
        grid.append(f'<line x1="{L}" y1="{y_of(t):.1f}" x2="{W - R}" y2="{y_of(t):.1f}" '
                    f'stroke="#ddd"/><text x="{L - 6}" y="{y_of(t) + 4:.1f}" font-size="11" '
                    f'text-anchor="end">{label}</text>')
    svg = (
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" '
        f'font-family="sans-serif">'
        f'<rect width="{W}" height="{H}" fill="white"/>{"".join(grid)}'
        + series(0, "#1f77b4", "dense QR", "")
        + series(1, "#d62728", "structured (block CGLS)", "6 3")
        + series(2, "#2ca02c", "exact engine (no maps)", "2 3", right=True)
        + f'<text x="{(W + L) / 2}" y="{H - 12}" font-size="12" text-anchor="middle">'
        f'horns (log)</text><text x="16" y="{(H - B + T) / 2}" font-size="12" '
        f'transform="rotate(-90 16 {(H - B + T) / 2})" text-anchor="middle">'
        f'wall time, one core (log)</text></svg>\n'
    )
    out = pathlib.Path(__file__).with_name("scaling.svg")
    out.write_text(svg, encoding="utf-8")
    print(out)


if __name__ == "__main__":
    main()
