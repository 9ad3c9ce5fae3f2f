"""Compares the campaign tables of two tapas trees by content (pyarrow only).

    python3 compare_tables.py TREE_A TREE_B [PATTERN ...]

PATTERN (default: ensemble_*.parquet realizations_*.parquet collapse_*.parquet) is a glob relative to each
tree. For every file matched in either tree: the same file must exist in the other, with the same schema
(key-value metadata ignored: it names the input paths, which differ between trees) and the same values,
row by row (NaN equal to NaN). Exit status 1 on any difference.
"""
import math
import pathlib
import sys

import pyarrow.parquet as pq

DEFAULT_PATTERNS = ["ensemble_*.parquet", "realizations_*.parquet", "collapse_*.parquet"]


def same_value(a, b):
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def compare(path_a, path_b):
    """Returns a list of differences (empty when the tables are equal)."""
    a, b = pq.read_table(path_a), pq.read_table(path_b)
    if not a.schema.equals(b.schema, check_metadata=False):
        return [f"schema differs:\n{a.schema.remove_metadata()}\nvs\n{b.schema.remove_metadata()}"]
    if a.num_rows != b.num_rows:
        return [f"{a.num_rows} rows vs {b.num_rows}"]
    diffs = []
    for name in a.column_names:
        ca, cb = a.column(name).to_pylist(), b.column(name).to_pylist()
        bad = [k for k, (x, y) in enumerate(zip(ca, cb)) if not same_value(x, y)]
        if bad:
            k = bad[0]
            diffs.append(f"column {name}: {len(bad)} rows differ, first row {k}: {ca[k]!r} vs {cb[k]!r}")
    return diffs


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    tree_a, tree_b = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    patterns = sys.argv[3:] or DEFAULT_PATTERNS
    names = sorted({p.relative_to(t).as_posix() for t in (tree_a, tree_b) for pat in patterns for p in t.glob(pat)})
    if not names:
        sys.exit(f"no tables matching {patterns} in {tree_a} or {tree_b}")
    failed = False
    for name in names:
        fa, fb = tree_a / name, tree_b / name
        missing = [str(f) for f in (fa, fb) if not f.is_file()]
        if missing:
            print(f"DIFFER {name}: missing {', '.join(missing)}")
            failed = True
            continue
        diffs = compare(fa, fb)
        table = pq.read_table(fa)
        if diffs:
            failed = True
            print(f"DIFFER {name}: " + "; ".join(diffs))
        else:
            print(f"equal  {name}: {table.num_rows} rows x {table.num_columns} columns")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
