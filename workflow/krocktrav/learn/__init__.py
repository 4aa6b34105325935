"""Learning: models, training, selection on validation, evaluation on test maps, MLflow."""
