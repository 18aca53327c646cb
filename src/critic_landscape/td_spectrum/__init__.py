"""td_spectrum"""
