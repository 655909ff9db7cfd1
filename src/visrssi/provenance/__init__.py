"""The workflow's own provenance: the DAG, each rule's code, dvc.yaml and dvc.lock, lineage, sessions."""
