"""Everything that touches MuJoCo: scenes and terrains, batched episodes, evaluation."""
