"""``python -m bench.human``: see :mod:`bench.human.cli`."""

import warnings

warnings.filterwarnings("ignore", message=r".*The DISPLAY environment variable is missing")

from bench.human.cli import main  # noqa: E402

if __name__ == "__main__":
    main()
