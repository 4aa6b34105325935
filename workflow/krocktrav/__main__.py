from krocktrav.cli import main

main()
