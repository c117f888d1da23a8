#!/usr/bin/env python3
"""Compares two bbi results folders table by table: same schema, same rows, same values
in every data column (`elapsed_s`, the wall time of a point, is the only column allowed to
differ), and the same normalized spec in the key-value metadata.

Usage: python3 tests/compare_results.py OLD_DIR NEW_DIR
Exit 0 when the folders agree, 1 with one line per difference otherwise. Needs pyarrow.
Used to check that a refactoring changes no result: run the same spec with the old and
the new binary, then compare.
"""

import sys
from pathlib import Path

import pyarrow.parquet as pq

TABLES = ["points", "ell", "kernels", "mc_spectra", "exact_spectra"]
VARYING = {"elapsed_s"}
SAME_META = ["bbi.schema_version", "bbi.spec_hash", "bbi.spec", "bbi.table"]


def compare(old_dir: Path, new_dir: Path) -> list[str]:
    problems = []
    for name in TABLES:
        old_path, new_path = old_dir / f"{name}.parquet", new_dir / f"{name}.parquet"
        if not old_path.exists() and not new_path.exists():
            continue  # a table of a later schema version, absent from both
        old, new = pq.read_table(old_path), pq.read_table(new_path)
        if old.schema.remove_metadata() != new.schema.remove_metadata():
            problems.append(f"{name}: schemas differ:\n{old.schema}\n---\n{new.schema}")
            continue
        if old.num_rows != new.num_rows:
            problems.append(f"{name}: {old.num_rows} rows before, {new.num_rows} after")
            continue
        for column in old.column_names:
            if column in VARYING:
                continue
            if not old.column(column).equals(new.column(column)):
                problems.append(f"{name}.{column}: values differ")
        old_meta = pq.read_metadata(old_path).metadata or {}
        new_meta = pq.read_metadata(new_path).metadata or {}
        for key in SAME_META:
            if old_meta.get(key.encode()) != new_meta.get(key.encode()):
                problems.append(f"{name}: metadata {key} differs")
        print(f"{name}: {old.num_rows} rows, {old.num_columns} columns agree")
    return problems


def main() -> int:
    if len(sys.argv) != 3:
        print("usage: python3 tests/compare_results.py OLD_DIR NEW_DIR", file=sys.stderr)
        return 2
    problems = compare(Path(sys.argv[1]), Path(sys.argv[2]))
    for line in problems:
        print(line)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
