"""The explorer's Jupyter front end: ipywidgets sliders around :meth:`Explorer.update`.

:func:`explore` builds an :class:`~flexgps.plotting._explorer.Explorer` and shows its sliders
(ipywidgets, the optional extra ``pip install 'flexgps[explore]'``); without ipywidgets it says
so in one line and draws the plan of the initial values instead, so a notebook still runs
top to bottom.
"""

from __future__ import annotations

import html

from flexgps.plotting._explorer import Explorer

#: The one line shown when ipywidgets is missing.
INSTALL = (
    "flexgps.explore: the sliders need ipywidgets, which is not installed: "
    "pip install 'flexgps[explore]' (showing the plan of the initial values)"
)


def widgets_available() -> bool:
    """True when ipywidgets can be imported."""
    try:
        import ipywidgets  # noqa: F401
    except ImportError:
        return False
    return True


def _in_ipython() -> bool:
    try:
        from IPython import get_ipython
    except ImportError:
        return False
    return get_ipython() is not None


def widget(ex: Explorer):
    """The ipywidgets box of ``ex``: sliders, the obstacle switch, a status line and the figure.

    Each change (on release: ``continuous_update=False``) calls ``ex.update`` with every
    control's value and shows the redrawn figure; a value that cannot be planned (an unreachable
    point, an obstacle that cannot be cleared) shows its one-line reason and keeps the figure.
    """
    import ipywidgets as widgets
    from IPython.display import display

    controls = {
        c.name: widgets.FloatSlider(
            value=ex.values[c.name], min=c.low, max=c.high, step=c.step,
            description=c.label, continuous_update=False, readout_format=".3g",
            style={"description_width": "9em"},
        )
        for c in ex.sliders.values()
    }  # fmt: skip
    controls["obstacle"] = widgets.Checkbox(value=ex.values["obstacle"], description="obstacle")
    status, out = widgets.HTML(), widgets.Output()

    def changed(_=None):
        try:
            ex.update(**{name: w.value for name, w in controls.items()})
        except (TypeError, ValueError) as err:
            line = (str(err) or type(err).__name__).splitlines()[0]
            status.value = f"<b>not planned</b>: {html.escape(line)}"
            return
        status.value = html.escape(ex.status())
        with out:
            out.clear_output(wait=True)
            display(ex.figure)

    for w in controls.values():
        w.observe(changed, names="value")
    changed()
    items = list(controls.values())
    columns = widgets.HBox([widgets.VBox(items[:5]), widgets.VBox(items[5:])])
    return widgets.VBox([columns, status, out])


def explore(
    scenario, *, seed: int = 0, ranges=None, grid: str = "base", interactive=None, **overrides
) -> Explorer:
    """Sliders that re-plan ``scenario`` in Jupyter (see :mod:`flexgps.plotting._explorer`).

    Args:
      scenario, seed, ranges, grid, **overrides: as for :class:`Explorer`.
      interactive: True shows the sliders (ImportError without ipywidgets); False draws the plan
        of the initial values; None (default) shows the sliders when ipywidgets is installed and
        this runs under IPython, else draws the plan (saying in one line, when ipywidgets is
        missing, how to install it).

    Returns:
      The :class:`Explorer` (``update`` it from code; ``figure`` is its figure).
    """
    ex = Explorer(scenario, seed=seed, ranges=ranges, grid=grid, **overrides)
    available = widgets_available()
    if interactive is None:
        interactive = available and _in_ipython()
        if not available:
            print(INSTALL)
    if interactive:
        if not available:
            raise ImportError(INSTALL)
        from IPython.display import display

        display(widget(ex))
        return ex
    ex.update()
    if _in_ipython():
        from IPython.display import display

        display(ex.figure)
    return ex
