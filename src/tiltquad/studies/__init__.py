"""The paper's study: every run, table and figure of the reproduction."""
