"""The one error type for bad input: the CLI prints it as one line and exits 2."""

from __future__ import annotations


class KitsukeInputError(ValueError):
    """Bad input: a message naming the file (and line or joint) and the problem.

    Parameters
    ----------
    where
        The file, ``file:line`` or ``file: joint NAME`` the problem is in.
    problem
        What is wrong, in a few words.
    """

    def __init__(self, where: str, problem: str) -> None:
        self.where = where
        self.problem = problem
        super().__init__(f"{where}: {problem}")
