"""Train a policy in the Gymnasium environment and evaluate it: Coulomb compensation fitted by least
squares from one episode (train/linear_policy.py), then the circle's G without and with it.

    python examples/train_policy.py [--quick]
"""

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "train"))
import linear_policy


def main(argv: list[str] | None = None) -> dict[str, float]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="accepted for the tests; the paper's circle is short already")
    p.parse_args(argv)
    result = linear_policy.main([])  # the paper's circle
    print(f"the policy removes {1 - result['g_policy_m'] / result['g_none_m']:.0%} of G on this circle")
    return result


if __name__ == "__main__":
    main()
