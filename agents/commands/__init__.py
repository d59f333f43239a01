"""The commands of ``lm-envs`` (one module each, with its ``main()``; ``scripts/`` holds thin
wrappers of the same). Imported only when their command runs, so ``lm-envs oracle`` needs
no torch."""
