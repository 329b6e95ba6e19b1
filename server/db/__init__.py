"""Storage: the engine factory, the models, the transaction scope and the migrations."""
