-- Secrets of this deployment, made at the first start that needs them and never served: the
-- key of the eval split's bootstrap resamples (docs/security.md, "Intervals and p-values on
-- eval"), so that no client can replicate or calibrate them.
CREATE TABLE deployment_secrets (
    name TEXT PRIMARY KEY,
    value TEXT NOT NULL
);
