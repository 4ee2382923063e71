"""``rmp diagnose``: the frozen-time linearisation of the error dynamics along the reference
(Remark of Section IV); its figures."""

from rmp.infra.study import Drawn, Table
from rmp.output.files import DIAGNOSE_SUMMARY

FIGURES = Drawn(
    package=__name__,
    tables=(Table(DIAGNOSE_SUMMARY, ("share_of_time",)),),
    drawn=((DIAGNOSE_SUMMARY, "diagnose"),),
)
