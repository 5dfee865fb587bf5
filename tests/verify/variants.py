"""Test scripts made from the shipped ``hcp``: renamed, with stated edits (shared by the tests
of the known-bad fixtures and of the verifier)."""

from dataclasses import dataclass

HCP_TITLE = 'script hcp "Help-based cooperation protocol (H1-H19, H12 and H14 fixed)"'


@dataclass(frozen=True)
class Variant:
    """``hcp`` renamed to ``name``, with a header saying why, and each ``old`` text (which must
    occur exactly once) replaced by ``new``."""

    name: str
    title: str
    why: tuple[str, ...]
    edits: tuple[tuple[str, str], ...]
    labels: frozenset[str] = frozenset()  # the rules whose expansions differ from hcp's

    def text(self, hcp: str) -> str:
        if hcp.count(HCP_TITLE) != 1:
            raise ValueError(f"hcp.ost has no single line {HCP_TITLE!r}")
        out = hcp.replace(HCP_TITLE, f'script {self.name} "{self.title}"')
        out = out.replace("protocol hcp = ", f"protocol {self.name} = ")
        out = out.replace("robots all use hcp\n", f"robots all use {self.name}\n")
        for old, new in self.edits:
            if out.count(old) != 1:
                raise ValueError(f"{self.name}: {old!r} occurs {out.count(old)} times in hcp.ost")
            out = out.replace(old, new)
        return "".join(f"# {line}\n" for line in self.why) + out


WITHOUT_X19 = Variant(
    "hcp-without-x19",
    "hcp without X19 and H13's guard",
    ("hcp: an owner that has not reached its object times out and stays silent to isblocked",),
    (
        ("  X19: (WAITING, R-isblocked, S-notblocked, -) if not-waiting-at-job\n", ""),
        ("BLOCKED) if waiting-at-job\n", "BLOCKED)\n"),
    ),
)
"""hcp with H13 unguarded and without X19: an owner that has not reached its object times out
like one that has, and stays silent to isblocked."""


WITHOUT_OFFER_GUARDS = Variant(
    "hcp-double-offer",
    "hcp without holding a BLOCKED robot with an offer out",
    (
        "hcp: a BLOCKED robot with an offer out resolves again, offering help to a second",
        "robot, broadcasts blocked, stays silent to isblocked and leaves BLOCKED unanswered",
    ),
    (
        *(
            (f"  {rule} if no-offer-out\n", f"  {rule}\n")
            for rule in (
                "H15: (BLOCKED, R-notblocked, -, WAITING)",
                "H16: (BLOCKED, C-blocked-timeout, S-blocked, -)",
                "H17: (BLOCKED, R-blocked, M-resolution, -)",
                "X17: (BLOCKED, C-partners-arrived, grasp, CARRYING)",
            )
        ),
        (
            "  X16: (BLOCKED, R-withdraw, S-help, WAITING) if no-offer-out ",
            "  X16: (BLOCKED, R-withdraw, S-help, WAITING) ",
        ),
        ("  X20: (BLOCKED, R-isblocked, S-notblocked, -) if offer-out\n", ""),
        (
            "  X21: (BLOCKED, R-withdraw, S-help, -) if offer-out"
            "        # ours: the same, held (H15)\n",
            "",
        ),
    ),
)
"""hcp as it was before a BLOCKED robot with an offer out was held until answered: its
M-resolution may offer help twice in one blocked stay, to two owners."""


WITHOUT_CARRY_REJECT = Variant(
    "hcp-carry-keeps-holding",
    "hcp without X22, X23: a carrying helper drops its requester's reject",
    ("hcp: a helper that has grasped ignores the reject of a requester that left its job",),
    (
        (
            "  X22: (CARRYING, R-reject, release, RETURNING) if subarea-unfinished\n"
            "  X23: (CARRYING, R-reject, release, I-RETURNING)\n",
            "",
        ),
    ),
)
"""hcp as it was before X22 and X23: the untimed model's deadlock at N = 3 with two n = 2
objects in subarea 0 (``docs/verify/hcp-untimed-deadlock-N3.md``) is a run of it."""
