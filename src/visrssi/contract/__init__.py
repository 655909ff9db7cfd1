"""The raw-data contract: the site description, the recording sessions and the poses table's schema."""
