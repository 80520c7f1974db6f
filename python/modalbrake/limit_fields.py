"""The fields of :class:`modalbrake.Limits` and their SI units, for every module that
reads or reports limits without needing the class itself."""

#: {field: SI unit} of every joint-limit field, in the order Limits takes them.
LIMIT_UNITS = dict(q_min="rad", q_max="rad", dq_max="rad/s", ddq_max="rad/s^2", dddq_max="rad/s^3",
                   tau_min="Nm", tau_max="Nm", dtau_max="Nm/s")
