"""Downloaders for public datasets (users who are online); lfdkit ships no third-party data."""

from lfdkit.datasets.cmu import CMU_BASE_URL, cmu_urls, download_cmu

__all__ = ["download_cmu", "cmu_urls", "CMU_BASE_URL"]
