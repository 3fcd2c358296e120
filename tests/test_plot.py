"""`cosim run --plot`'s figure (cosim.commands.plot): a panel per variable, the unit the FMU
declares on its y axis, and an array's legend beside its panel, never over the curves."""
import math

from cosim.commands.plot import figure_of


def test_each_panel_has_its_unit_and_its_legend_outside_the_curves():
    columns = ["time", "plant.q[1]", "plant.q[2]", "controller.a_hat[0]", "controller.a_hat[1]", "controller.a_hat[2]", "m.flag"]
    units = ["s", "rad", "rad", None, None, None, None]
    rows = [(0.01 * k, math.sin(k / 10), math.cos(k / 10), 10.0, 5.0 + k / 100, k / 50, k % 2) for k in range(101)]
    figure = figure_of(columns, rows, units)
    try:
        figure.canvas.draw()
        renderer = figure.canvas.get_renderer()
        q, a_hat, flag = figure.axes
        assert [ax.get_title(loc="left") for ax in figure.axes] == ["plant.q", "controller.a_hat", "m.flag"]
        assert (q.get_ylabel(), a_hat.get_ylabel(), flag.get_ylabel()) == ("[rad]", "", "")
        for ax in (q, a_hat):
            legend, area = ax.get_legend().get_window_extent(renderer), ax.get_window_extent(renderer)
            assert legend.x0 >= area.x1, (legend, area)  # beside the panel: no curve is hidden under it
            assert legend.x1 <= figure.bbox.x1 + 0.5  # and within the figure
        assert flag.get_legend() is None  # one curve: its title names it
    finally:
        import matplotlib.pyplot as plt

        plt.close(figure)
