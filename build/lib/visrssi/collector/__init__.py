"""The collector: the HTTP service BLE gateways POST to, writing the raw contract (docs/collector.md)."""
