from kitsuke.cli import main

raise SystemExit(main())
