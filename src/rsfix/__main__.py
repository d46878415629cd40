from rsfix._cli.entry import main

raise SystemExit(main())
