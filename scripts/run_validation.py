#!/usr/bin/env python3
"""The validation experiment alone (same as `glfd validate`): writes validation.json, the figures and the
Meshcat replay pages of (a) tool down and (b) pitched back into --out (default ./glfd_demo_output)."""

import sys

from glfd_drake.cli import main

if __name__ == "__main__":
    sys.exit(main(["validate", *sys.argv[1:]]))
