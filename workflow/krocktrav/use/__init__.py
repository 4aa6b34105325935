"""Using a trained model: traversability maps, explanations, planning."""
