"""The solid's writers and figures: VTX fields of the layer, the ridge profile against the model."""

from __future__ import annotations

import numpy as np

from soft_wetting.solid.kelvin_voigt import KelvinVoigtLayer, LoadSpec


def field_writers(model: KelvinVoigtLayer, rundir, comm):
    """One VTX writer of the displacement and the velocity (`fields/solid_displacement.bp`)."""
    from dolfinx.io import VTXWriter

    return [VTXWriter(comm, rundir.fields_dir / "solid_displacement.bp",
                      [model.d_n, model.v_n], engine="BP4")]


def write_fields(writers, model: KelvinVoigtLayer) -> None:
    for w in writers:
        w.write(model.t)


def profile_figure(rundir, xi, H, steady, ana, load: LoadSpec) -> None:
    """The final lab-frame profile, the co-moving steady one and the model (`solid_profile.png`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    window = np.abs(xi) <= 10
    ax.plot(xi[window], H[window], "o", ms=2.5, label="lab frame, final step")
    if steady is not None:
        sw = np.abs(steady[0]) <= 10
        ax.plot(steady[0][sw], steady[1][sw], "s", ms=2.0, mfc="none", label="co-moving steady")
    if ana is not None:
        ax.plot(xi[window], ana["profile"][window], "k-", lw=1, label="analytical (MODEL §5.3)")
    ax.set_xlabel("ξ / ℓ (load centre at 0)")
    ax.set_ylabel("H / ℓ")
    ax.set_title(f"solid ridge, V = {load.speed:g}")
    ax.legend()
    fig.tight_layout()
    fig.savefig(rundir.figures_dir / "solid_profile.png", dpi=120)
    plt.close(fig)
