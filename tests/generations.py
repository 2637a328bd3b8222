"""A generation as a part's ``update`` sees it, for tests of one part."""

from qe.evaluation.records import Evaluation
from qe.parts import Generation


def generation(evaluation: Evaluation, center: Evaluation | None = None, index: int = 0) -> Generation:
    """Generation ``index`` with these offspring's and centre's episodes (no offspring record)."""
    return Generation(index, None, evaluation, center if center is not None else evaluation)
