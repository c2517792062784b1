"""The papers' study drivers, each run by ``gaitjax study NAME [OPTIONS]`` (or
``python -m gaitjax.studies.NAME``): batches of rollouts through the one batched evaluator
(:mod:`gaitjax.batch`), results written through :mod:`gaitjax.store`.

=========  ==================================================================================
name       what it runs
=========  ==================================================================================
``rise``   RiSE feedforward against feedback force profiles on the wall (Figs. 8-9)
``biped``  the biped's Table 1, the two courses with the gait selector (Table 3), Figs. 7-8
=========  ==================================================================================
"""

#: study name -> (module, one-line description)
STUDIES = {
    "rise": ("gaitjax.studies.rise", "RiSE feedforward vs feedback force profiles on the wall (Figs. 8-9)"),
    "biped": ("gaitjax.studies.biped", "biped Table 1, the two courses with the gait selector (Table 3), Figs. 7-8"),
}

__all__ = ["STUDIES"]
