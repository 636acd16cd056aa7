"""What a user calls: the catalogue functions (with automatic arguments), sequences, the transition table and tour."""
