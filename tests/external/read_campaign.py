"""An external client reads a tapas campaign tree as one hive-partitioned dataset (pyarrow only).

    python3 read_campaign.py CAMPAIGN_DIR

Checks, for the campaign of tests/external/campaign.toml: row counts of taps/configs/contacts, the hive
columns L, h, realization, and that every configuration has N = ceil(h L) grains.
"""
import math
import pathlib
import sys

import pyarrow.dataset as ds


def table(root, name):
    files = sorted(str(p) for p in pathlib.Path(root).glob("**/" + name))
    return ds.dataset(files, format="parquet", partitioning=ds.partitioning(flavor="hive"),
                      partition_base_dir=root).to_table()


def main():
    root = sys.argv[1].rstrip("/")
    taps = table(root, "taps.parquet")
    configs = table(root, "configs.parquet")
    contacts = table(root, "contacts.parquet")
    for col in ("L", "h", "realization"):
        assert col in taps.column_names, (col, taps.column_names)
    systems = {(8.3, 6): math.ceil(6 * 8.3), (10.3, 5): math.ceil(5 * 10.3)}
    # 2 systems x 2 realizations x (1 prepared + 2 taps).
    assert taps.num_rows == 12, taps.num_rows
    expected_rows = sum(n * 3 * 2 for n in systems.values())
    assert configs.num_rows == expected_rows, (configs.num_rows, expected_rows)
    assert contacts.num_rows > configs.num_rows, contacts.num_rows
    # pyarrow infers `L=8.3` as a string partition value: cast it, as any reader of a hive tree must.
    seen = set(zip((float(v) for v in configs.column("L").to_pylist()), configs.column("h").to_pylist(),
                   configs.column("realization").to_pylist()))
    assert seen == {(l, h, r) for (l, h) in systems for r in (0, 1)}, seen
    print(f"external read ok: {taps.num_rows} taps, {configs.num_rows} grain rows, "
          f"{contacts.num_rows} contacts, partitions {sorted(seen)}")


if __name__ == "__main__":
    main()
