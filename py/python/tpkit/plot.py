"""Figures with matplotlib (optional: ``pip install matplotlib``): the weighting functions of a
TP model (the paper's Fig. 3), a closed-loop response (Fig. 4), and two models' weights side by
side (a hull comparison). Each function returns the matplotlib ``Figure``.
"""
from __future__ import annotations


def _pyplot():
    try:
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("tpkit's plots need matplotlib: pip install matplotlib") from e
    return plt


def _names(model, names):
    if names is None:
        return [f"p{n}" for n in range(model.nparams)]
    if len(names) != model.nparams:
        raise ValueError(f"one name per parameter: {len(names)} names for {model.nparams} parameters")
    return list(names)


def weights(model, *, names=None, modes=None, title: str | None = None):
    """The weighting functions of every mode (or of ``modes``), one panel per mode.

    Parameters
    ----------
    model : TPModel
        The model.
    names : sequence of str, optional
        Parameter names for the x labels (default p0, p1, ...).
    modes : sequence of int, optional
        Which modes to draw (default all).
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
        One axes per mode, one line per weighting function.
    """
    plt = _pyplot()
    labels = _names(model, names)
    modes = list(range(model.nparams)) if modes is None else list(modes)
    fig, axes = plt.subplots(len(modes), 1, figsize=(6, 2.2 * len(modes)), squeeze=False)
    for ax, n in zip(axes[:, 0], modes):
        x, w = model.grid_points(n), model.weights(n)
        for j in range(w.shape[1]):
            ax.plot(x, w[:, j], label=f"w{n},{j + 1}")
        ax.set_xlabel(labels[n])
        ax.set_ylabel("weight")
        ax.legend(loc="best", fontsize="small")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def compare_weights(a, b, *, labels=("a", "b"), names=None, title: str | None = None):
    """The weighting functions of two models of the same S(p) (e.g. two hulls), mode by mode:
    ``a`` solid, ``b`` dashed.

    Parameters
    ----------
    a, b : TPModel
        Models on the same parameters.
    labels : (str, str)
        Their names in the legends.
    names : sequence of str, optional
        Parameter names for the x labels.
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
        One axes per mode with the weighting functions of both models.
    """
    if a.nparams != b.nparams:
        raise ValueError(f"the models have {a.nparams} and {b.nparams} parameters")
    plt = _pyplot()
    xl = _names(a, names)
    fig, axes = plt.subplots(a.nparams, 1, figsize=(6, 2.2 * a.nparams), squeeze=False)
    for n, ax in enumerate(axes[:, 0]):
        for model, label, style in ((a, labels[0], "-"), (b, labels[1], "--")):
            x, w = model.grid_points(n), model.weights(n)
            for j in range(w.shape[1]):
                ax.plot(x, w[:, j], style, label=f"{label} w{n},{j + 1}")
        ax.set_xlabel(xl[n])
        ax.set_ylabel("weight")
        ax.legend(loc="best", fontsize="x-small", ncol=2)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def response(resp, *, state_names=None, title: str | None = None):
    """A closed-loop response: each state with its estimate, and the inputs.

    Parameters
    ----------
    resp : ClosedLoopResponse
        The response.
    state_names : sequence of str, optional
        Names of the states (default x0, x1, ...).
    title : str, optional
        The figure's title (the status is added when the run stopped early).

    Returns
    -------
    matplotlib.figure.Figure
        One axes per state (state solid, estimate dashed) and one for the inputs.
    """
    plt = _pyplot()
    n = resp.states.shape[1]
    names = [f"x{k}" for k in range(n)] if state_names is None else list(state_names)
    fig, axes = plt.subplots(n + 1, 1, figsize=(6, 1.8 * (n + 1)), sharex=True, squeeze=False)
    for k, ax in enumerate(axes[:n, 0]):
        ax.plot(resp.time, resp.states[:, k], label=names[k])
        ax.plot(resp.time, resp.estimates[:, k], "--", label=f"{names[k]} estimate")
        ax.set_ylabel(names[k])
        ax.legend(loc="best", fontsize="small")
    ax = axes[n, 0]
    for j in range(resp.inputs.shape[1]):
        ax.plot(resp.time, resp.inputs[:, j], label=f"u{j}")
    ax.set_ylabel("input")
    ax.set_xlabel("t [s]")
    ax.legend(loc="best", fontsize="small")
    heading = title or ""
    if not resp.success:
        heading = f"{heading} ({resp.status.value} at t = {resp.stopped_at})".strip()
    if heading:
        fig.suptitle(heading)
    fig.tight_layout()
    return fig


def stability_region(region, *, labels=None, title: str | None = None):
    """A certified-against-observed stability map: one dot per initial state coloured by what
    the simulation showed, ringed when certified, and the certified boundary.

    Parameters
    ----------
    region : StabilityRegion
        From :func:`tpkit.stability_region`.
    labels : (str, str), optional
        Axis labels (default x<i>(0)).
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import numpy as np

    from .options import Observed

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 5.5))
    g0, g1 = np.meshgrid(region.values0, region.values1, indexing="ij")
    colors = {Observed.CONVERGED: "tab:green", Observed.NOT_CONVERGED: "tab:orange", Observed.LEFT_DOMAIN: "tab:purple",
              Observed.DIVERGED: "tab:red"}
    for outcome, color in colors.items():
        sel = region.observed == outcome
        if sel.any():
            ax.scatter(g0[sel], g1[sel], s=18, color=color, label=outcome.value.replace("_", " "))
    if region.certified.any():
        ax.scatter(g0[region.certified], g1[region.certified], s=70, facecolors="none", edgecolors="black", label="certified")
    if len(region.boundary):
        ax.plot(region.boundary[:, 0], region.boundary[:, 1], color="black", lw=1.5, label="certified boundary")
    s0, s1 = region.states
    lab = labels or (f"x{s0}(0)", f"x{s1}(0)")
    ax.set_xlabel(lab[0])
    ax.set_ylabel(lab[1])
    ax.legend(loc="upper right", fontsize="small")
    ax.set_title(title or f"certified ({region.counts['certified']}) vs observed ({region.counts['converged']} converged)")
    fig.tight_layout()
    return fig


__all__ = ["weights", "compare_weights", "response", "stability_region"]
