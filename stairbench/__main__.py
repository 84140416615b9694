from stairbench.cli import main

# guarded: a spawned worker (the analysis draws its figures in one) imports this module again
if __name__ == "__main__":
    raise SystemExit(main())
