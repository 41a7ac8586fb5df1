"""The paper's objectives g_A-g_F as CasADi costs."""
