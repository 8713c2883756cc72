"""minimal_controller.py with one sign error, for the tests: the force feedback of (16) enters with the
wrong sign (u = x_d'' + M_r^-1 (K_r e + B_r e' + e_F)), so in contact the foot pushes the harder the more the
force exceeds its reference. Started as minimal_controller.py is."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import minimal_controller  # noqa: E402 - the example beside this file, not a package


class BrokenController(minimal_controller.MinimalController):
    def answer(self, state, ref) -> None:  # noqa: ANN001 - the example's message types
        # e_F = F_d - F enters (16) with a minus sign; flipping F_d and F about each other flips it
        pad = np.array([0.0, self.pad_weight])
        f_tared = np.array(state.force) + pad
        ref.force = (2.0 * f_tared - np.array(ref.force)).tolist()  # F_d' - F = -(F_d - F)
        super().answer(state, ref)


def main() -> int:
    minimal_controller.MinimalController = BrokenController
    return minimal_controller.main()


if __name__ == "__main__":
    sys.exit(main())
