from stairbench.cli import main

raise SystemExit(main())
