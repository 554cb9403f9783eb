"""LMLS estimator: the likelihood map (eqs. 21–26), credible regions, the source estimate."""

from companion.estimator.credible_region import CredibleRegion, smallest_credible_region, tempered
from companion.estimator.likelihood_map import LikelihoodMap
from companion.estimator.source_estimate import ReadingTracker, SourceEstimate, estimate_source

__all__ = [
    "CredibleRegion",
    "LikelihoodMap",
    "ReadingTracker",
    "SourceEstimate",
    "estimate_source",
    "smallest_credible_region",
    "tempered",
]
