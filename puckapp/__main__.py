from puckapp.cli.main import main

raise SystemExit(main())
