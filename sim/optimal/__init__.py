"""The trajectory optimiser (docs/optimal.md): the least eq 8 energy over families of controllers, run through the one loop."""
