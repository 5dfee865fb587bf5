from baselines.bench.cli import main

raise SystemExit(main())
