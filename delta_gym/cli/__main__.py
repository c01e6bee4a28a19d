"""``python -m delta_gym.cli``: the ``delta-gym`` command."""

from delta_gym.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
