from rastercli.cli import main

main()
