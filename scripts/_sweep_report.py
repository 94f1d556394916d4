"""What the sweep-study reports share (``study_3d_directions.py``, ``study_3d_dt.py``):
the command line (``--results`` a sweep's table to copy in, ``--note``, ``-o``), the
copy of the table's kept columns into ``docs/data/``, and the report written from it."""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd


def parser(doc: str, report: Path) -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=doc.split("\n")[0])
    ap.add_argument("--results", type=Path, help="a sweep's results.csv to copy in first")
    ap.add_argument("--note", default=None, help="the runs' commit and date, for the report")
    ap.add_argument("-o", "--out", type=Path, default=report)
    return ap


def keep(df: pd.DataFrame, columns, data: Path) -> None:
    """The table's ``columns`` (those it has) to ``data``, the committed table."""
    data.parent.mkdir(parents=True, exist_ok=True)
    df[[c for c in columns if c in df.columns]].to_csv(data, index=False)


def write(data: Path, note: str | None, out: Path, report) -> None:
    """``report(table, note)`` of the committed table to ``out`` (the note by default:
    the cdem version of the runs)."""
    df = pd.read_csv(data)
    note = note or f"the runs by cdem {df.cdem_version.dropna().iloc[0]}"
    out.write_text(report(df, note))
    print(f"wrote {out}")
