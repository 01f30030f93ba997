"""Run directories on disk: ``results.h5`` (:mod:`.results`), ``summary.json`` (:mod:`.summary`),
the trip log (:mod:`.triplog`)."""
