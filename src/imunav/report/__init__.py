"""Figures and reports (matplotlib is imported inside the functions that draw).

``document`` is the one markdown / HTML renderer (tables, headings, figures); ``evaluation`` shows
an :class:`~imunav.evaluate.EvaluationReport` (``imunav evaluate``'s summary, the error plot);
``plots`` and ``paper_figures`` draw runs and the paper's Figures 3-6; ``reproduce`` writes the
reproduction report from ``paper_values`` (the paper's numbers), ``experiments`` (the Monte-Carlo
runners) and ``sections`` / ``sections_translation`` (its prose); ``acceptance`` is the Monte-Carlo
accuracy table.
"""
