"""The learning layer: kernel RLS, cross-validation, the recognition experiments, the mechanism analysis, the
ablations and the paper's reproduction."""
