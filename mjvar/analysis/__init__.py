"""The reproduction's analysis: the verdict rules of docs/reproduction/RULES.md
(`rules`), the behaviour classes (`behaviour`), the committed data (`data`), one definition
per claim of the paper and the verdicts derived from the data (`claims`), and the tables
and figures REPRODUCTION.md shows (`tables`, `figures`, to follow); the compact results
themselves, collected from a sweep and written out as claims (`results`)."""
