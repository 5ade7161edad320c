"""``python -m symcontrol.app.problems > docs/problem-files.md``: the problem file's reference, from the schema."""

from symcontrol.app.problems.schema import markdown

if __name__ == "__main__":
    print(markdown(), end="")
