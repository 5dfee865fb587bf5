"""``python -m train --module cooperation|search|motion [--robots all|0|0,1] [--algo ...]
--total-timesteps T --seed S --out DIR [--config key=value ...] [--resume]``"""

from __future__ import annotations

import sys

from train.args import parse_args
from train.run import train


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        train(args)
    except ValueError as exc:
        print(f"python -m train: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
