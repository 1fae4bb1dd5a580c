"""The project's one error type for bad input: every problem of a file or option, at once."""


class ConfigError(ValueError):
    """A configuration file is unreadable or invalid; `problems` holds one message per problem.

    Each problem names the file, the field and what is wrong: `<file>: <field path>: <problem>`.
    """

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__('\n'.join(self.problems))
