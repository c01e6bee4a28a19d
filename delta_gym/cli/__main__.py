"""``python -m delta_gym.cli``: the ``delta-gym`` command."""

from delta_gym.cli import main

raise SystemExit(main())
