"""The paper's experiments, each a command that writes its table, summary and figures."""
