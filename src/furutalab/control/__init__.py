"""Controller and observer designs (LQ, OFSMC, DOB, swing-up) and the compiled blocks that run them."""
