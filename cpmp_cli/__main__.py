from cpmp_cli.cli import main

main()
