from rastercli.cli import run

run()
