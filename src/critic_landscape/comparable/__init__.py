"""comparable"""
