"""The error of leaf formulas, in a module of its own: the command line catches it without importing the formula
parser (sympy, CasADi)."""


class FormulaError(ValueError):
    """A leaf formula that does not parse or breaks a rule of optimization fabrics."""
