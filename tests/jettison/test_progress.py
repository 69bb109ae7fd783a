"""The progress bar's rate is this run's, and a resume is said."""

import io
import time

from campaign.progress import Progress
from jettison.progress import Bar, spinner


def test_a_resumed_run_says_so_and_counts_only_its_own_samples():
    out = io.StringIO()
    bar = Bar(out)
    p = Progress(total=1000, done=600, found=600)     # 600 found on disk before any was computed
    bar(p)
    time.sleep(0.2)
    p.done = 700
    bar(p)
    text = out.getvalue()
    assert text.startswith("resumed: 600 of 1000 samples already done\n")
    first, second = text.splitlines()[1:3]
    assert "600/1000 samples" in first and "?/s" in first
    rate = float(second.split(" failed, ")[1].split("/s")[0])
    assert 100 / 0.5 < rate < 100 / 0.2 * 1.01          # 100 samples in about 0.2 s, not 700


def test_watching_a_campaign_from_halfway_rates_what_this_client_saw():
    """``submit --wait`` builds a new Progress from each status answer: its own start time is not
    the campaign's, so the rate comes from the bar's observations."""
    out = io.StringIO()
    bar = Bar(out)
    bar(Progress(total=200, done=100))
    time.sleep(0.2)
    bar(Progress(total=200, done=150))
    rate = float(out.getvalue().splitlines()[1].split(" failed, ")[1].split("/s")[0])
    assert 50 / 0.5 < rate < 50 / 0.2 * 1.01
    assert "resumed" not in out.getvalue()


def test_the_spinner_says_what_and_how_long():
    out = io.StringIO()
    with spinner("compiling the simulation kernel", out):
        time.sleep(0.05)
    assert out.getvalue().splitlines() == ["compiling the simulation kernel ...",
                                           "compiling the simulation kernel ... done in 0 s"]
