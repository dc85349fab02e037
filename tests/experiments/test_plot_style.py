"""The report's plain log-axis labels."""

import pytest
from matplotlib.figure import Figure

from mpadapt.experiments.plot_style import plain_log_ticks


@pytest.mark.parametrize("low, high, wanted", [(25.0, 90.0, ["30", "50"]),
                                               (0.7, 22.0, ["1", "2", "3", "5", "10", "20"]),
                                               (0.15, 0.6, ["0.2", "0.3", "0.5"])])
def test_plain_log_ticks_label_1_2_3_5_times_powers_of_ten_as_plain_numbers(low, high, wanted):
    fig = Figure()
    ax = fig.subplots()
    ax.set_yscale("log")
    ax.set_ylim(low, high)
    plain_log_ticks(ax.yaxis)
    fig.canvas.draw()  # the Agg canvas of a plain Figure: labels are set when drawn
    shown = [t.get_text() for t in ax.get_yticklabels() if low <= t.get_position()[1] <= high]
    assert shown == wanted
    assert all(t.get_text() == "" for t in ax.yaxis.get_minorticklabels())
