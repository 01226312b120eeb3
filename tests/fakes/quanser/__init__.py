"""A fake of Quanser's ``quanser`` package for the tests (the real one comes with the Quanser SDK)."""
