"""Direct transcription of the TOPP (CasADi): the shared NLP, and the methods solving it with
Ipopt (``casadi``), HiGHS (``casadi-highs``) and sequential QPs (``casadi-ipqp``)."""
