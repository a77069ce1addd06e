"""Speed of the information extraction: log table + edges along rows and columns.

Prints, for the simulated lab frame at 512 x 480 and 1280 x 1024, the median time of
``table.apply`` + ``extract_edges`` on rows and on columns, beside the bare pass (cv2.LUT +
central difference + threshold) measured in the same run, and their ratio. One thread.

    python benchmarks/bench_extract.py [--runs N]
"""

from __future__ import annotations

import argparse

from _common import (
    add_engine_option,
    bare_pass,
    lab_frame,
    median_ms,
    print_table,
    ratio,
    single_thread,
)

from vislandmark import LogTable, extract_edges


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=300, help="timed runs per figure")
    add_engine_option(parser)
    args = parser.parse_args()
    single_thread()
    table = LogTable.thesis()
    bare = bare_pass(table)

    def extract(log, axis):
        return extract_edges(log, axis=axis, engine=args.engine)

    rows = []
    for width, height in [(512, 480), (1280, 1024)]:
        frame = lab_frame(width, height)
        log = table.apply(frame)
        t_bare = median_ms(lambda f=frame: bare(f), args.runs)
        t_apply = median_ms(lambda f=frame: table.apply(f), args.runs)
        t_rows = median_ms(lambda f=frame: extract(table.apply(f), "rows"), args.runs)
        t_cols = median_ms(lambda f=frame: extract(table.apply(f), "cols"), args.runs)
        n_rows, n_cols = len(extract_edges(log)), len(extract_edges(log, axis="cols"))
        rows.append(
            [
                f"{width}x{height}",
                t_bare,
                t_apply,
                t_rows,
                ratio(t_rows, t_bare),
                n_rows,
                t_cols,
                ratio(t_cols, t_bare),
                n_cols,
            ]
        )
    print_table(
        f"apply + extract_edges, engine {args.engine}, median ms (one thread)",
        [
            "frame",
            "bare pass",
            "apply",
            "apply+rows",
            "rows/bare",
            "edges",
            "apply+cols",
            "cols/bare",
            "edges",
        ],
        rows,
    )
    print("\naim: 512x480 apply+rows <= 0.5 ms and within 3x of the bare pass")


if __name__ == "__main__":
    main()
