"""puckapp.analysis"""
