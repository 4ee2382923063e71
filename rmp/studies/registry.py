"""The studies rmp offers, as objects (rmp.infra.study): the command line registers a command
for each of STUDIES, ``rmp plot`` draws what any of DRAWN draws from a folder, ``rmp verify``
checks a study's folder by its Study. Adding a study: a package beside these and a line here
(docs/architecture.md)."""

from __future__ import annotations

from rmp.studies import (
    compare,
    diagnose,
    geodesics,
    lambda_study,
    peer,
    robustness,
    sensitivity,
    stability,
    tasks,
    tune,
)

STUDIES = (
    compare.STUDY,
    lambda_study.STUDY,
    robustness.STUDY,
    sensitivity.STUDY,
    geodesics.STUDY,
    stability.STUDY,
    peer.STUDY,
    tasks.STUDY,
)
DRAWN = (*STUDIES, tune.FIGURES, diagnose.FIGURES)
