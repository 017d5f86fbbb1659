"""The old module path of ``repatt-experiments``, run with ``python -m``: refused, naming the new one.

The committed ``run_meta.json`` files name ``repatt-experiments ...``, which is unchanged;
this old module path prints one line naming the new one and exits with status 2.
"""
import sys

NEW = "python -m repatt_ros.tools.experiments.cli"


def main(argv=None) -> int:
    args = " ".join(sys.argv[1:] if argv is None else argv)
    sys.stderr.write(f"sim_world.experiments.cli has moved: run `{NEW} {args}`".rstrip()
                     + " (or `repatt-experiments`, unchanged)\n")
    return 2


if __name__ == "__main__":
    sys.exit(main())
