from robocon.cli import main

main()
