from polyshear.cli import main

raise SystemExit(main())
