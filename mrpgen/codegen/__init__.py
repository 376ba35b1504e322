"""Code generation: function specs -> one joint CSE each -> printers -> jinja2 templates."""
