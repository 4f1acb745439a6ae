"""Refresh the docs' figures from a finished default study: the snapshot, then the tables.

    python scripts/update_docs.py results          # write docs/results/, rewrite the tables
    python scripts/update_docs.py --check           # exit 1 if a table differs from the snapshot

The snapshot (``docs/results/``: ``headline.csv``, ``run.json`` and the
figures the docs show) is written from ``RESULTS`` (:mod:`pplc.report.snapshot`);
then every ``<!-- snapshot:NAME -->`` block of ``README.md`` and
``docs/*.md`` is rendered from it. ``make test`` runs the same check.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pplc.io import UserInputError, atomic_path
from pplc.report import snapshot

ROOT = Path(__file__).resolve().parent.parent


def pages() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", nargs="?", type=Path, help="results root of a finished default study")
    ap.add_argument("--check", action="store_true", help="only check the tables against the snapshot")
    ap.add_argument("--commit", help="the run's commit, where its MLflow store does not record one")
    ap.add_argument("--date", help="the run's date (default: the summary's modification date)")
    args = ap.parse_args(argv)
    target = ROOT / snapshot.SNAPSHOT
    if not args.check:
        if args.results is None:
            ap.error("name the results root, or pass --check")
        summary = args.results / "eval" / "summary.csv"
        if not summary.is_file():
            raise UserInputError("not found; it is written by the 'evaluate' stage", file=summary)
        for path in snapshot.write(args.results, target, commit=args.commit, date=args.date):
            print(f"wrote {path.relative_to(ROOT)}")
        for page in pages():
            text = page.read_text(encoding="utf-8")
            new = snapshot.refresh(text, target)
            if new != text:
                with atomic_path(page) as tmp:
                    Path(tmp).write_text(new, encoding="utf-8")
                print(f"refreshed {page.relative_to(ROOT)}")
    stale = snapshot.stale_blocks(pages(), target)
    for line in stale:
        print(f"stale table: {line}", file=sys.stderr)
    return 1 if stale else 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except UserInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
