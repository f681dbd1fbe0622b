"""The user-facing analyses, one module per family of CLI verbs.

==============  ==========================  ============================================
module          verbs                       returns
==============  ==========================  ============================================
``linear``      ``static``, ``modes``       StaticResult, ModesResult
``steady``      ``simulate``                SimulationResult
``sweep``       ``sweep``                   SweepResult
``hb``          ``hb``                      FrequencyResponse (:mod:`modelgen.responses`)
``shooting``    ``shoot``                   list of FrequencyResponse (with switched branches)
``loadshare``   ``loadshare``               LoadShareResult (composite: simulate per case)
==============  ==========================  ============================================

Each takes a :class:`~modelgen.pipeline.Model` and settings. The numerics
they drive live in :mod:`modelgen.solvers`, which never imports an analysis.
"""
