"""``python -m bench``: see :mod:`bench.cli`."""

import warnings

# On a headless machine importing dm_control probes GLFW, which warns that DISPLAY is unset.
# Nothing here renders on screen, so the warning is noise.
warnings.filterwarnings("ignore", message=r".*The DISPLAY environment variable is missing")

from bench.cli import main  # noqa: E402

if __name__ == "__main__":
    main()
