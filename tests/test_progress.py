"""Progress output: a bar for people, a few plain lines for logs."""
import io
import sys

from sfaloc import progress as prog


def test_a_log_file_gets_one_line_per_ten_percent(monkeypatch, capsys):
    monkeypatch.delenv("SFALOC_BATCH", raising=False)
    monkeypatch.delenv("TQDM_DISABLE", raising=False)
    monkeypatch.delitem(sys.modules, "ipykernel", raising=False)
    monkeypatch.setattr(sys, "stderr", io.StringIO())  # make ... > log: not a terminal
    assert prog.batch_mode()
    assert list(prog.progress(range(50), desc="rendering x")) == list(range(50))
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 10 and lines[-1].startswith("  rendering x: 50/50 (100 %)")
    assert "\r" not in sys.stderr.getvalue() and sys.stderr.getvalue() == ""


def test_a_terminal_gets_a_bar(monkeypatch):
    class Tty(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.delenv("SFALOC_BATCH", raising=False)
    monkeypatch.delenv("TQDM_DISABLE", raising=False)
    monkeypatch.delitem(sys.modules, "ipykernel", raising=False)
    monkeypatch.setattr(sys, "stderr", Tty())
    assert not prog.batch_mode()
    monkeypatch.setenv("SFALOC_BATCH", "1")  # what sfaloc.artefact.runbook sets for make
    assert prog.batch_mode()


def test_under_the_runbook_progress_goes_to_its_console_file(monkeypatch, tmp_path, capsys):
    channel = tmp_path / "nb.progress"
    monkeypatch.setenv(prog.CHANNEL, str(channel))
    prog.note("trained the network in 12 s")
    assert channel.read_text() == "trained the network in 12 s\n" and capsys.readouterr().out == ""
    monkeypatch.delenv(prog.CHANNEL)
    prog.note("anywhere else it is printed")
    assert capsys.readouterr().out == "  anywhere else it is printed\n"
