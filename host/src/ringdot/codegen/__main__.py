"""``python -m ringdot.codegen [--check] [--vectors]``.

Without options: regenerate the files derived from registers.yaml and board.yaml. ``--vectors``
also re-baselines the shared test vectors (protocol/vectors), which only an explicit request may
change. ``--check``: write nothing, exit 1 naming every stale file (vectors included).
"""

import argparse
import sys

from ringdot.codegen import all_outputs, repo_root, stale


def main() -> int:
    parser = argparse.ArgumentParser(prog="python -m ringdot.codegen", description=__doc__)
    parser.add_argument("--check", action="store_true", help="fail if a generated file is stale")
    parser.add_argument(
        "--vectors", action="store_true", help="also rewrite the shared vectors (protocol/vectors)"
    )
    args = parser.parse_args()
    root = repo_root()
    if args.check:
        bad_derived = stale(root, baselines=False)
        bad_vectors = stale(root, derived=False)
        for p in bad_derived:
            print(f"stale generated file: {p.relative_to(root)} (run: python -m ringdot.codegen)")
        for p in bad_vectors:
            print(
                f"stale shared vector: {p.relative_to(root)} "
                "(re-baseline deliberately: python -m ringdot.codegen --vectors)"
            )
        return 1 if bad_derived or bad_vectors else 0
    for path, text in all_outputs(root, baselines=args.vectors):
        if not path.exists() or path.read_text() != text:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(path.suffix + ".tmp")
            tmp.write_text(text)
            tmp.replace(path)
            print(f"wrote {path.relative_to(root)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
