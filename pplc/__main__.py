import sys

from pplc import cpu

try:  # before anything loads numpy or torch (PPLC_CPU: pplc.cpu)
    cpu.pin()
except ValueError as exc:
    print(f"error: {exc}", file=sys.stderr)
    raise SystemExit(2) from None

from pplc.cli import main  # noqa: E402

raise SystemExit(main())
