"""The project's MuJoCo reality of the flexible PUMA thrower (see ../README.md)."""
