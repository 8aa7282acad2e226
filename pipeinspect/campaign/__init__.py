"""Monte-Carlo fault-injection campaigns: many drawn scenarios, each a normal reproducible run.

The names below are imported on first use: importing a sub-module (a command's CLI) does not
load every dependency of the package."""

from __future__ import annotations

from pipeinspect.lazy import lazy_attributes

_WHERE = {
    "Campaign": "pipeinspect.campaign.runner",
    "CampaignOptions": "pipeinspect.campaign.runner",
    "run_campaign": "pipeinspect.campaign.runner",
    "DrawnRun": "pipeinspect.campaign.sampling",
    "draw_run": "pipeinspect.campaign.sampling",
    "CampaignSpec": "pipeinspect.campaign.spec",
    "load_spec": "pipeinspect.campaign.spec",
    "spec_from_dict": "pipeinspect.campaign.spec",
}

__all__ = ["Campaign", "CampaignOptions", "CampaignSpec", "DrawnRun", "draw_run", "load_spec", "run_campaign", "spec_from_dict"]

__getattr__ = lazy_attributes(__name__, _WHERE)
