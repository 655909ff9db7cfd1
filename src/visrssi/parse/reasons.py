"""The quarantine's reasons (docs/data-format.md): why a line or a reading was not kept."""

# Line-level reasons: the whole POST is quarantined with its verbatim text.
LINE_NOT_JSON = "line_not_json"
LINE_BAD_FIELDS = "line_bad_fields"
BODY_NOT_JSON = "body_not_json"
BODY_NOT_ARRAY = "body_not_array"
NO_GATEWAY_ELEMENT = "no_gateway_element"
GATEWAY_MISMATCH = "gateway_mismatch"
UNKNOWN_GATEWAY = "unknown_gateway"
DUPLICATE_POST = "duplicate_post"
DUPLICATE_SEQ = "duplicate_seq"
# Reading-level reasons: one element of an otherwise good body.
READING_NOT_OBJECT = "reading_not_object"
MISSING_FIELD = "missing_field"
MISTYPED_FIELD = "mistyped_field"
BAD_MAC = "bad_mac"
RSSI_OUT_OF_RANGE = "rssi_out_of_range"
BAD_TIMESTAMP = "bad_timestamp"
OUTSIDE_SESSION = "timestamp_outside_session"
UNKNOWN_BEACON = "unknown_beacon"

LINE_REASONS = (LINE_NOT_JSON, LINE_BAD_FIELDS, BODY_NOT_JSON, BODY_NOT_ARRAY, NO_GATEWAY_ELEMENT,
                GATEWAY_MISMATCH, UNKNOWN_GATEWAY, DUPLICATE_POST, DUPLICATE_SEQ)
READING_REASONS = (READING_NOT_OBJECT, MISSING_FIELD, MISTYPED_FIELD, BAD_MAC, RSSI_OUT_OF_RANGE,
                   BAD_TIMESTAMP, OUTSIDE_SESSION, UNKNOWN_BEACON)

