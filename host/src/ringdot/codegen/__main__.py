"""``python -m ringdot.codegen [--check]``: regenerate derived files, or fail if any is stale."""

import sys

from ringdot.codegen import all_outputs, repo_root, stale


def main() -> int:
    root = repo_root()
    if "--check" in sys.argv[1:]:
        bad = stale(root)
        for p in bad:
            print(f"stale generated file: {p.relative_to(root)} (run: python -m ringdot.codegen)")
        return 1 if bad else 0
    for path, text in all_outputs(root):
        if not path.exists() or path.read_text() != text:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(path.suffix + ".tmp")
            tmp.write_text(text)
            tmp.replace(path)
            print(f"wrote {path.relative_to(root)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
