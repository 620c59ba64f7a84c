"""Fit settings shared by the stages that fit superquadrics."""

from __future__ import annotations

from dataclasses import dataclass

from ..geometry.fit import FitConfig


@dataclass(frozen=True)
class FitParams:
    """The fit settings shared by block, regrow and fill (Appendix: the same throughout)."""

    w: float = 0.02
    C: float = 1.0
    normalized_pdf: bool = False
    n_iter: int = 16
    lm_steps: int = 2
    tau_start: float = 4.0
    tau_end: float = 1.0
    band: float = 2.0

    def fit_config(self) -> FitConfig:
        return FitConfig(w=self.w, C=self.C, normalized_pdf=self.normalized_pdf,
                         n_iter=self.n_iter, lm_steps=self.lm_steps,
                         tau_start=self.tau_start, tau_end=self.tau_end, band=self.band)
