from rsfix._cli.main import main

raise SystemExit(main())
