"""Derivatives assembled call by call: constraint Jacobian, Hessians, grouping."""
