from pplc.cli import main

raise SystemExit(main())
