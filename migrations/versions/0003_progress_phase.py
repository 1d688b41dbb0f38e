"""jobs.progress_phase and progress_message: a running job waiting for (or building) the
planner cache says so

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-20 18:50:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0003"
down_revision: str | None = "0002"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("jobs") as batch:
        batch.add_column(sa.Column("progress_phase", sa.String(32), nullable=True))
        batch.add_column(sa.Column("progress_message", sa.Text(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("jobs") as batch:
        batch.drop_column("progress_message")
        batch.drop_column("progress_phase")
