"""Rig bring-up, end to end (docs/bringup.md): connect, record, identify, tune and certify, run, export, report;
orchestration of the library's own steps, resumable (:mod:`furutalab.bringup.steps`)."""
