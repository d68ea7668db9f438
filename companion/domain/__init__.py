"""The domain: ports, dwell and block types, exceptions, typed settings fields; imports nothing of ours."""
